"""How far the achieved goal moves within the episodes of a run's replay, epoch by epoch.

    python benchmarks/replay_motion.py RESULTS/runs/FetchPickAndPlace/her/seed111 [--lift 0.02]

Reads the run's checkpoint (an unfinished run keeps one). On the object tasks the achieved goal
is the object's position, so this says how often exploration moves the object at all, the
precondition of hindsight relabelling teaching anything about it: a relabelled goal differs
from where the object started only where the object moved. Printed per epoch of exploring
episodes (the random episodes first): the share of episodes whose achieved goal ends more than
1 and 5 cm from where it started, and, with --lift, the share whose height rose by more than
that many metres at some step (Fetch's z coordinate is the goal's third).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gcrl_bench.envs import task_spec
from gcrl_bench.run.budgets import Budget
from gcrl_bench.run.records import RunFolder, read_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder: RESULTS/runs/TASK/AGENT/seedS")
    parser.add_argument("--lift", type=float, help="also count episodes lifting it this high")
    args = parser.parse_args()

    config = read_json(args.run / "config.json")
    task, seed = task_spec(config["task"]), config["seed"]
    budget = Budget(**config["budget"])
    folder = RunFolder(args.run.parents[3], task.name, args.run.parent.name, seed)
    checkpoint = folder.load_checkpoint()
    if checkpoint is None:
        raise SystemExit(f"{args.run} has no checkpoint (a finished run keeps none)")
    buffer = checkpoint["trainer"]["buffer"]
    achieved = buffer["achieved_goals"][: buffer["size"]]  # [N, T+1, goal_dim], oldest first
    if buffer["episodes_seen"] > buffer["size"]:
        raise SystemExit("the replay has dropped its oldest episodes; epochs cannot be told apart")
    moved = np.linalg.norm(achieved[:, -1] - achieved[:, 0], axis=-1)
    lifted = achieved[:, :, 2].max(axis=1) - achieved[:, 0, 2]

    per_epoch = budget.cycles(task) * budget.episodes_per_cycle
    random_count = len(achieved) - checkpoint["trainer"]["epoch"] * per_epoch
    print(f"{task.name} {config['label']} seed {seed}: {len(achieved)} episodes in the replay")
    header = "episodes              moved > 1 cm  moved > 5 cm"
    print(header + (f"  lifted > {args.lift:g} m" if args.lift else ""))
    groups = [("random", slice(0, random_count))]
    for epoch in range(checkpoint["trainer"]["epoch"]):
        start = random_count + epoch * per_epoch
        groups.append((f"epoch {epoch + 1}", slice(start, start + per_epoch)))
    for name, part in groups:
        line = f"{name:<20} {np.mean(moved[part] > 0.01):13.3f} {np.mean(moved[part] > 0.05):13.3f}"
        if args.lift:
            line += f" {np.mean(lifted[part] > args.lift):15.3f}"
        print(line)


if __name__ == "__main__":
    main()
