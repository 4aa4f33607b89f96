"""The multi-step agents next to HER: success curves on the same seeds, and each target's cost.

    python benchmarks/multistep_learning.py learn --runs FetchReach:3 GridEmpty25:3 GridEmpty25:10
    python benchmarks/multistep_learning.py cost --runs FetchReach:3 GridEmpty25:10

`learn` trains every agent with gcrl_bench.trainer's loop on each task (with n steps) and seed,
writes one JSON per run under OUT/runs/, rewritten after each epoch (a complete run is skipped
when the script is run again, an incomplete one restarts), and gathers them into OUT/curves.csv.
HER has no n: its runs serve every n of a task.
`cost` times `agent.update(batch)` and the target alone on one batch shared by all agents (the
same networks, warm-up excluded) and writes OUT/cost.csv. OUT defaults to results/multistep
(git-ignored). Use --threads 1 when running two of these side by side.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import statistics
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import torch

from gcrl_bench.baselines.agents import AGENTS
from gcrl_bench.baselines.td3 import GoalTD3
from gcrl_bench.budgets import get_budget
from gcrl_bench.collect import collect
from gcrl_bench.envs import task_spec
from gcrl_bench.trainer import Trainer, seeded_envs

MULTI_STEP = ["mher", "mher-lambda", "is-mher", "tmher-lambda", "qr-mher", "br-mher"]
SEEDS = [111, 222, 333, 444, 555]  # the study's seeds


def parse_run(text: str) -> tuple[str, int]:
    task, _, n = text.partition(":")
    return task, int(n or 3)


def build(name: str, task: str, n: int, seed: int, **settings) -> GoalTD3:
    Agent = AGENTS[name]
    if name != "her":  # HER's window is one step whatever n is
        settings["n_steps"] = n
    return Agent(task_spec(task), Agent.Config(**settings), seed=seed)


def learn(args: argparse.Namespace) -> None:
    budget = get_budget(args.budget)
    if args.epochs:
        budget = dataclasses.replace(budget, epochs=args.epochs)
    runs_dir = args.out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    for task, n in args.runs:
        for seed in args.seeds:
            for name in args.agents:
                label = f"{task}_her" if name == "her" else f"{task}_n{n}_{name}"
                path = runs_dir / f"{label}_{budget.name}{budget.epochs}_seed{seed}.json"
                if path.exists() and json.loads(path.read_text())["complete"]:
                    continue
                trainer = Trainer(build(name, task, n, seed), budget, seed)
                records = []
                while not trainer.done:  # the run file is rewritten after every epoch
                    records.append(trainer.run_epoch().to_dict())
                    run = dict(
                        agent=name, task=task, n=1 if name == "her" else n, seed=seed,
                        budget=budget.name, complete=trainer.done, epochs=records,
                    )  # fmt: skip
                    path.write_text(json.dumps(run, indent=1))
                    success = records[-1]["success_rate"]
                    print(f"{label} seed {seed} epoch {trainer.epoch}: success {success:.2f} "
                          f"({trainer.wall_time:.0f} s)", flush=True)  # fmt: skip
    write_curves(runs_dir, args.out / "curves.csv")


def write_curves(runs_dir: Path, path: Path) -> None:
    """One row per (run, epoch) of every run so far, complete or not."""
    run_fields = ["agent", "task", "n", "seed", "budget", "complete"]
    epoch_fields = ["epoch", "success_rate", "env_steps", "updates", "wall_time"]
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, run_fields + epoch_fields)
        writer.writeheader()
        for run_path in sorted(runs_dir.glob("*.json")):
            run = json.loads(run_path.read_text())
            for record in run["epochs"]:
                row = {k: run[k] for k in run_fields} | {k: record[k] for k in epoch_fields}
                writer.writerow(row)
    print(f"wrote {path}")


def time_ms(step: Callable[[], object]) -> float:
    start = time.perf_counter()
    step()
    return 1000 * (time.perf_counter() - start)


def cost(args: argparse.Namespace) -> None:
    rows = []
    for task, n in args.runs:
        collector = build("her", task, n, seed=0)
        envs = seeded_envs(task, 12, seed=0)
        episodes = [collect(envs, collector, mode).episodes for mode in ("random", "explore")]
        windows = build("mher", task, n, seed=0)  # any multi-step agent samples n-step windows
        agents = [build(name, task, n, seed=0) for name in args.agents]
        for agent in (windows, *agents):
            for batch_of_episodes in episodes:
                agent.store(batch_of_episodes)
        batch = windows.sample()  # 1024 transitions, the same for every agent
        update_ms: dict[str, list[float]] = {agent.name: [] for agent in agents}
        target_ms: dict[str, list[float]] = {agent.name: [] for agent in agents}
        # rounds over the agents, so that other load on the machine hits them alike; an even
        # number of updates each, half of them with the delayed actor step
        for _ in range(2 + args.repeats):
            for agent in agents:
                update_ms[agent.name].append(time_ms(partial(agent.update, batch)))
                target_ms[agent.name].append(time_ms(partial(agent.clipped_target, batch)))
        for agent in agents:  # the first two rounds are the warm-up
            row = dict(
                task=task, n=n, agent=agent.name, batch=len(batch.obs),
                threads=torch.get_num_threads(), update_ms=median_ms(update_ms[agent.name][2:]),
                target_ms=median_ms(target_ms[agent.name][2:]),
            )  # fmt: skip
            rows.append(row)
            print(f"{task} n={n} {agent.name:>13}: update {row['update_ms']:7.1f} ms, "
                  f"target {row['target_ms']:6.1f} ms", flush=True)  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cost.csv"
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {path} (medians of {args.repeats} interleaved rounds)")


def median_ms(times: list[float]) -> float:
    return round(statistics.median(times), 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=["learn", "cost"])
    parser.add_argument(
        "--runs", nargs="+", type=parse_run,
        default=[("FetchReach", 3), ("GridEmpty25", 3), ("GridEmpty25", 10)],
        help="TASK:N pairs, N the steps of the multi-step agents (3 if left out)",
    )  # fmt: skip
    parser.add_argument("--agents", nargs="+", default=["her", *MULTI_STEP], choices=list(AGENTS))
    parser.add_argument("--seeds", nargs="+", type=int, default=SEEDS[:1])
    parser.add_argument("--budget", default="quick")
    parser.add_argument("--epochs", type=int, help="stop after this many epochs of the budget")
    parser.add_argument("--repeats", type=int, default=20, help="timed updates per agent, even")
    parser.add_argument("--threads", type=int, help="torch threads (1 to run two side by side)")
    parser.add_argument("--out", type=Path, default=Path("results/multistep"))
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.mode == "learn":
        learn(args)
    else:
        cost(args)


if __name__ == "__main__":
    main()
