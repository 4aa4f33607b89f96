"""MMHER and WGCSL next to HER: success curves on the same seeds, and MMHER's extra cost per update.

    python benchmarks/mmher_wgcsl.py learn --tasks FetchReach GridEmpty25 --seeds 111 --threads 1
    python benchmarks/mmher_wgcsl.py cost --tasks FetchReach GridEmpty25 --threads 1

`learn` trains each agent with gcrl_bench.trainer (the same loop as `train`, one epoch at a time so
progress shows) on each task and seed under a budget (quick by default), and writes OUT/runs/*.json
after every epoch (a finished run is skipped when the script is run again) and OUT/curves.csv.
`cost` times, on one batch of 1024 shared by both agents, HER's update and MMHER's, and MMHER's two
extra pieces: one world-model step (512 transitions, Table 2) and the target with its imagined
rollout, against HER's target; it writes OUT/cost.csv. OUT defaults to results/mmher_wgcsl
(git-ignored).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

from gcrl_bench.baselines.agents import AGENTS
from gcrl_bench.budgets import get_budget
from gcrl_bench.collect import collect
from gcrl_bench.envs import task_spec
from gcrl_bench.trainer import Trainer, seeded_envs

SEEDS = [111, 222, 333, 444, 555]  # the study's seeds


def learn(args: argparse.Namespace) -> None:
    budget = get_budget(args.budget)
    if args.epochs:
        budget = dataclasses.replace(budget, epochs=args.epochs)
    runs_dir = args.out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    for task in args.tasks:
        for seed in args.seeds:
            for name in args.agents:
                path = runs_dir / f"{task}_{name}_{budget.name}{budget.epochs}_seed{seed}.json"
                if path.exists() and len(json.loads(path.read_text())["epochs"]) == budget.epochs:
                    continue
                Agent = AGENTS[name]
                trainer = Trainer(Agent(task_spec(task), Agent.Config(), seed=seed), budget, seed)
                run = dict(agent=name, task=task, seed=seed, budget=budget.name,
                           budget_fields=dataclasses.asdict(budget), epochs=[])  # fmt: skip
                while not trainer.done:
                    record = trainer.run_epoch()
                    run["epochs"].append(record.to_dict())
                    path.write_text(json.dumps(run, indent=1))
                    print(f"{task} {name} seed {seed} epoch {record.epoch}: success "
                          f"{record.success_rate:.2f} ({record.wall_time:.0f} s)", flush=True)  # fmt: skip
    write_curves(runs_dir, args.out / "curves.csv")


def write_curves(runs_dir: Path, path: Path) -> None:
    """One row per (run, epoch) of every run, finished or not."""
    fields = [
        "agent",
        "task",
        "seed",
        "budget",
        "epoch",
        "success_rate",
        "env_steps",
        "updates",
        "wall_time",
    ]
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fields)
        writer.writeheader()
        for run_path in sorted(runs_dir.glob("*.json")):
            run = json.loads(run_path.read_text())
            for record in run["epochs"]:
                writer.writerow(
                    {**{k: run[k] for k in fields[:4]}, **{k: record[k] for k in fields[4:]}}
                )
    print(f"wrote {path}")


def time_ms(step: Callable[[], object]) -> float:
    start = time.perf_counter()
    step()
    return 1000 * (time.perf_counter() - start)


def cost(args: argparse.Namespace) -> None:
    rows = []
    for task in args.tasks:
        spec = task_spec(task)
        her = AGENTS["her"](spec, AGENTS["her"].Config(), seed=0)
        mmher = AGENTS["mmher"](spec, AGENTS["mmher"].Config(), seed=0)
        envs = seeded_envs(task, 12, seed=0)
        for mode in ("random", "explore"):
            episodes = collect(envs, her, mode).episodes
            her.store(episodes)
            mmher.store(episodes)
        batch = mmher.sample()  # 1024 transitions, the same for both agents
        pieces = {
            "her_update": lambda: her.update(batch),
            "mmher_update": lambda: mmher.update(batch),  # one model step + the TD3 step
            "her_target": lambda: her.clipped_target(batch),
            "mmher_target": lambda: mmher.clipped_target(batch),  # n - 1 imagined steps
            "model_step": lambda: mmher.train_model(1),
        }
        times: dict[str, list[float]] = {key: [] for key in pieces}
        # interleaved rounds, so that other load on the machine hits every piece alike; the first
        # two are warm-up, and an even number of updates puts half of them on delayed actor steps
        for round_ in range(2 + args.repeats):
            for key, piece in pieces.items():
                elapsed = time_ms(piece)
                if round_ >= 2:
                    times[key].append(elapsed)
        ms = {key: statistics.median(values) for key, values in times.items()}
        row = dict(task=task, n=mmher.config.n_steps, batch=len(batch.obs), threads=torch.get_num_threads(),
                   **{f"{key}_ms": round(value, 1) for key, value in ms.items()},
                   extra_ms=round(ms["mmher_update"] - ms["her_update"], 1))  # fmt: skip
        rows.append(row)
        print(f"{task}: HER update {ms['her_update']:.1f} ms, MMHER update {ms['mmher_update']:.1f} ms "
              f"(+{row['extra_ms']:.1f} ms: model step {ms['model_step']:.1f} ms, target "
              f"{ms['mmher_target']:.1f} ms vs HER's {ms['her_target']:.1f} ms)")  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cost.csv"
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {path} (medians of {args.repeats} interleaved rounds)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=["learn", "cost"])
    parser.add_argument("--tasks", nargs="+", default=["FetchReach", "GridEmpty25"])
    parser.add_argument(
        "--agents", nargs="+", default=["her", "mmher", "wgcsl"], choices=list(AGENTS)
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=SEEDS[:1])
    parser.add_argument("--budget", default="quick")
    parser.add_argument(
        "--epochs", type=int, default=None, help="stop after this many epochs of the budget"
    )
    parser.add_argument("--repeats", type=int, default=20, help="timed rounds, even (cost)")
    parser.add_argument(
        "--threads", type=int, default=None, help="torch threads (1 on a shared machine)"
    )
    parser.add_argument("--out", type=Path, default=Path("results/mmher_wgcsl"))
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.mode == "learn":
        learn(args)
    else:
        cost(args)


if __name__ == "__main__":
    main()
