"""The plan's time estimate against runs that were made: how far `gcrl-bench run`'s "roughly N
min" is from the wall time the runs took.

    python benchmarks/estimate_check.py                       # the quick track's submissions
    python benchmarks/estimate_check.py benchmarks/results    # results folders instead

For each run (a submission's, or a results folder's finished one) it rebuilds the run's spec
from its record, asks the planner for the run's estimate, and prints the two side by side, with
the CPU the run was made on: the estimate is for a 2-core machine running two runs at a time
with one torch thread each, so only such runs test it.

Other work on the machine slows some epochs of a run and not others, so the table also sets the
plan's cost of one later epoch (after the first, which holds the random episodes) beside the
fastest tenth of the runs' later epochs: the 10th percentile of their wall times.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
from pathlib import Path

from gcrl_bench.run.budgets import FIELDS as BUDGET_FIELDS
from gcrl_bench.run.budgets import get_budget
from gcrl_bench.run.plugins import agent_class, recorded_n
from gcrl_bench.run.schedule import estimate_seconds
from gcrl_bench.run.specs import RunSpec

SUBMISSIONS = Path("leaderboard/submissions/quick")


def spec_of(agent: str, task: str, seed: int, budget: dict, config: dict) -> RunSpec:
    """The spec that makes a run of this record: its budget's changed fields as --set keys."""
    preset = get_budget(budget["name"])
    changed = tuple(
        (key, str(value)) for key, value in budget.items() if getattr(preset, key) != value
    )
    n_setting = recorded_n(agent_class(agent), config.get("n_steps"))
    return RunSpec(
        agent=agent, task=task, seed=seed, budget=budget["name"], settings=n_setting + changed
    )


Run = tuple[RunSpec, float, str, list[float]]  # spec, wall time, CPU, later epochs' seconds


def later_epoch_seconds(records: list[dict]) -> list[float]:
    """Each epoch's wall time after the first, from the records' cumulative wall times."""
    times = [record["wall_time"] for record in records]
    return [after - before for before, after in itertools.pairwise(times)]


def submitted_runs() -> list[Run]:
    runs = []
    for path in sorted(SUBMISSIONS.glob("*.json")):
        document = json.loads(path.read_text())
        for run in document["runs"]:
            spec = spec_of(
                document["agent"], run["task"], run["seed"], run["budget"], run["config"]
            )
            cpu = run.get("cpu", {}).get("model", "?")
            runs.append((spec, run["wall_time"], cpu, later_epoch_seconds(run["epoch_records"])))
    return runs


def folder_runs(root: Path) -> list[Run]:
    runs = []
    for final in sorted(root.glob("runs/*/*/seed*/final.json")):
        config = json.loads((final.parent / "config.json").read_text())
        wall_time = json.loads(final.read_text())["wall_time"]
        spec = spec_of(
            config["agent"], config["task"], config["seed"], config["budget"], config["config"]
        )
        epochs = json.loads((final.parent / "epochs.json").read_text())["epochs"]
        cpu = config.get("cpu", {}).get("model", "?")
        runs.append((spec, wall_time, cpu, later_epoch_seconds(epochs)))
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "folders", nargs="*", type=Path, help="results folders (default: the quick submissions)"
    )
    args = parser.parse_args()
    runs = [run for folder in args.folders for run in folder_runs(folder)] or submitted_runs()
    groups: dict[tuple[str, str, str, str], list[Run]] = {}
    for run in runs:
        spec, _, cpu, _ = run
        changed = [(k, v) for k, v in spec.settings if k in BUDGET_FIELDS]  # n is in the label
        budget = spec.budget + "".join(f",{k}={v}" for k, v in changed)
        groups.setdefault((spec.task, spec.label, budget, cpu), []).append(run)
    print(
        "| task | agent | budget | CPU | runs | measured min (median) | estimate min | ratio "
        "| later epoch s, fastest tenth | estimate s | ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (task, label, budget, cpu), group in sorted(groups.items()):
        spec = group[0][0]
        measured = statistics.median(wall_time for _, wall_time, _, _ in group) / 60
        estimate = estimate_seconds(spec) / 60
        row = f"| {task} | {label} | {budget} | {cpu} | {len(group)} | {measured:.1f} | "
        row += f"{estimate:.1f} | {estimate / measured:.2f} |"
        epochs = [seconds for *_, later in group for seconds in later]
        if len(epochs) >= 2:
            fastest = statistics.quantiles(epochs, n=10)[0]
            last_epoch = estimate_seconds(spec, done=spec.resolved.budget.epochs - 1)
            row += f" {fastest:.0f} | {last_epoch:.0f} | {last_epoch / fastest:.2f} |"
        else:
            row += " | | |"
        print(row)


if __name__ == "__main__":
    main()
