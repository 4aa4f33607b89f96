"""Do `--overlap`, `--precision bf16` or `--compile` change what an agent learns? The same runs
in each mode.

    python benchmarks/modes_learning.py --task FetchReach --budget quick
    python benchmarks/modes_learning.py --task GridEmpty9 --epochs 5
    python benchmarks/modes_learning.py --task FetchPush --epochs 20

For each seed, trains the agent once per mode: serial fp32 (the study's protocol), `--overlap`
(episodes from an actor one cycle older), `--precision bf16` (serial, updates under bf16
autocast) and all of `--overlap --precision bf16 --compile` (the fastest way to run; needs a C++
compiler). The modes alternate within each seed, so a slower stretch of the machine falls on
all of them alike. On a CPU without bf16 matrix units, where torch's bf16 is many times slower
than fp32, the modes "serial bf16 simulated" and "overlap bf16 simulated" run the bf16 mode with
its matrix products done as bf16 hardware does them, at about fp32's speed (`bf16_numerics.py`
says how and checks it against torch's kernels); they are asked for by name.

Prints each epoch's test success as it ends, each run's curve, then per mode the mean over
seeds at each epoch and the seconds per epoch. `GridEmpty<n>` names any n x n
empty grid (`grid_task(n)`; 9x9 is small enough for HER at the study's protocol).

With `--record FILE`, each finished run is appended to FILE as one JSON line, runs already in it
are skipped, and the table covers every run in it: several processes (say one per seed) can share
one file, and a rerun after an interruption only trains what is missing. With `--checkpoints DIR`
as well, a run saves itself to DIR after every epoch and a rerun goes on from its last epoch, as
`gcrl-bench run` does: for runs of hours (FetchPush in the bf16 modes on a CPU without bf16 units).
"""

from __future__ import annotations

import argparse
import json
import re
import time
from pathlib import Path

import numpy as np
from bf16_numerics import simulated

from gcrl_bench.baselines.precision import cpu_has_bf16_units
from gcrl_bench.baselines.threads import set_torch_threads
from gcrl_bench.envs import TaskSpec, grid_task, task_spec
from gcrl_bench.run.budgets import Budget, get_budget, with_settings
from gcrl_bench.run.plugins import agent_class, build_config
from gcrl_bench.run.records import RunFolder
from gcrl_bench.run.trainer import Trainer

MODES = {  # name: (overlap, precision, compiled, bf16 products simulated in fp32)
    "serial fp32": (False, "fp32", False, False),
    "overlap fp32": (True, "fp32", False, False),
    "serial bf16": (False, "bf16", False, False),
    "overlap bf16 compile": (True, "bf16", True, False),
    "serial bf16 simulated": (False, "bf16", False, True),
    "overlap bf16 simulated": (True, "bf16", False, True),
}
SIMULATED = [mode for mode, (*_, simulate) in MODES.items() if simulate]


def resolve_task(name: str) -> TaskSpec:
    grid = re.fullmatch(r"GridEmpty(\d+)", name)
    return grid_task(int(grid.group(1))) if grid else task_spec(name)


def train(
    agent_name: str,
    spec: TaskSpec,
    budget: Budget,
    seed: int,
    overlap: bool,
    precision: str,
    compiled: bool,
    simulate: bool,
    checkpoints: RunFolder | None = None,
) -> tuple[list[float], list[float]]:
    """Test success after each epoch, and seconds per epoch, of one run; with a folder for its
    checkpoint, saved after every epoch and resumed from."""
    Agent = agent_class(agent_name)
    agent = Agent(spec, build_config(Agent, {}), seed=seed)
    successes, seconds = [], []
    trainer = Trainer(agent, budget, seed, overlap, precision, compiled)
    with trainer, simulated(simulate):
        state = checkpoints.load_checkpoint() if checkpoints else None
        if state is not None:
            trainer.load_state_dict(state["trainer"])
            successes, seconds = map(list, state["records"])
            print(f"  seed {seed}: resumed after epoch {trainer.epoch}", flush=True)
        while not trainer.done:
            start = time.perf_counter()
            successes.append(trainer.run_epoch().success_rate)
            seconds.append(time.perf_counter() - start)
            if checkpoints:
                records = (successes, seconds)  # the runner's checkpoint keeps its epoch records
                checkpoints.save_checkpoint({"trainer": trainer.state_dict(), "records": records})
            print(
                f"  seed {seed}, epoch {len(successes)}/{budget.epochs}: success "
                f"{successes[-1]:.2f}, {seconds[-1]:.0f} s",
                flush=True,
            )
    return successes, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="FetchReach")
    parser.add_argument("--agent", default="her")
    parser.add_argument("--budget", default="paper")
    parser.add_argument("--epochs", type=int, default=None, help="overrides the budget's")
    parser.add_argument("--seeds", type=int, nargs="+", default=[111, 222, 333])
    real_modes = [mode for mode in MODES if mode not in SIMULATED]
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=real_modes)
    parser.add_argument("--threads", type=int, default=1, help="torch threads of the learner")
    parser.add_argument("--record", type=Path, help="JSON lines of finished runs, shared, resumed")
    parser.add_argument("--checkpoints", type=Path, help="a folder for unfinished runs' states")
    args = parser.parse_args()
    set_torch_threads(args.threads)
    spec = resolve_task(args.task)
    settings = {} if args.epochs is None else {"epochs": str(args.epochs)}
    budget = with_settings(get_budget(args.budget), settings)
    print(
        f"{args.agent} on {spec.name}, budget {budget.name} ({budget.epochs} epochs), "
        f"seeds {args.seeds}, {args.threads} torch thread(s)",
        flush=True,
    )

    setting = {
        "agent": args.agent,
        "task": spec.name,
        "budget": budget.name,
        "epochs": budget.epochs,
    }
    emulated = [mode for mode in args.modes if MODES[mode][1] == "bf16" and mode not in SIMULATED]
    if emulated and not cpu_has_bf16_units():
        print(
            "note: this CPU has no bf16 matrix units (AVX512-BF16 or AMX), so torch emulates bf16 "
            f"and {', '.join(emulated)} run many times slower; the modes "
            f"{', '.join(SIMULATED)} give bf16's numerics at about fp32's speed",
            flush=True,
        )
    runs = read_runs(args.record, setting)
    for seed in args.seeds:
        for mode in args.modes:
            if (mode, seed) in runs:
                continue
            checkpoints = None
            if args.checkpoints:  # a run folder's layout: DIR/runs/<task>/<run>/seed<seed>/
                run = f"{args.agent},{budget.name},{budget.epochs},{mode.replace(' ', ',')}"
                checkpoints = RunFolder(args.checkpoints, spec.name, run, seed)
            success, took = train(args.agent, spec, budget, seed, *MODES[mode], checkpoints)
            runs[mode, seed] = success, took
            if args.record:
                run = {**setting, "mode": mode, "seed": seed, "success": success, "seconds": took}
                with args.record.open("a") as record:
                    record.write(json.dumps(run) + "\n")
            if checkpoints:
                checkpoints.checkpoint.unlink()  # the run is in the record now; its replay is large
            shown = " ".join(f"{s:.2f}" for s in success)
            print(f"{mode}, seed {seed}: {shown} ({np.median(took):.1f} s / epoch)", flush=True)
    print_table(runs, budget.epochs)


def read_runs(record: Path | None, setting: dict) -> dict:
    """(mode, seed) -> (success per epoch, seconds per epoch) of the record's runs of a setting."""
    runs = {}
    if record and record.exists():
        for line in record.read_text().splitlines():
            run = json.loads(line)
            if all(run[key] == value for key, value in setting.items()):
                runs[run["mode"], run["seed"]] = run["success"], run["seconds"]
    return runs


def print_table(runs: dict, epochs: int) -> None:
    modes = [mode for mode in MODES if any(m == mode for m, _ in runs)]
    print("\nmean test success over the seeds of each mode, epoch by epoch")
    print("| mode | seeds | " + " | ".join(map(str, range(1, epochs + 1))) + " | s / epoch |")
    print("|---|---|" + "---|" * (epochs + 1))
    for mode in modes:
        seeds = sorted(seed for m, seed in runs if m == mode)
        means = np.mean([runs[mode, seed][0] for seed in seeds], axis=0)
        seconds = np.median([s for seed in seeds for s in runs[mode, seed][1]])
        cells = [f"{m:.2f}" for m in means] + [f"{seconds:.1f}"]
        print(f"| {mode} | {', '.join(map(str, seeds))} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
