"""Success curves of several agents side by side, read from `gcrl-bench run` results folders.

    python benchmarks/curves.py results/grid results/grid-n10 --task GridEmpty25 --every 2

Reads every run under the folders' runs/, finished or still going, and prints one Markdown table
per task: a row per epoch with the gradient updates done by then, a column per run label (HER's
first, so each curve reads next to it), each cell the test success averaged over the seeds that
reached that epoch, their count in brackets when it is not all of them. The training itself is
`gcrl-bench run`; this only lines its records up.
"""

from __future__ import annotations

import argparse
import statistics
from collections import defaultdict
from pathlib import Path

from gcrl_bench.run.records import RunFolder, run_folders

Curves = dict[str, dict[str, dict[int, list[dict]]]]  # task -> label -> seed -> epoch records


def load_curves(folders: list[Path]) -> Curves:
    curves: Curves = defaultdict(lambda: defaultdict(dict))
    for root in folders:
        if not (root / "runs").is_dir():
            raise SystemExit(f"{root} is not a results folder of gcrl-bench run (no runs/)")
        for task, label, seed in run_folders(root):
            records = RunFolder(root, task, label, seed).read_epochs()
            if records:
                if seed in curves[task][label]:
                    raise SystemExit(f"{task} {label} seed {seed} is in more than one folder")
                curves[task][label][seed] = records
    return curves


def curve_table(
    runs: dict[str, dict[int, list[dict]]], every: int = 1, until: int | None = None
) -> list[str]:
    labels = sorted(runs, key=lambda label: (label != "her", label))
    epochs = max(len(records) for seeds in runs.values() for records in seeds.values())
    epochs = min(epochs, until or epochs)
    lines = [
        "| epoch | updates | " + " | ".join(labels) + " |",
        "|---|---|" + "---|" * len(labels),
    ]
    for epoch in range(1, epochs + 1):
        if epoch % every and epoch != epochs:
            continue
        cells, updates = [], set()
        for label in labels:
            reached = [r[epoch - 1] for r in runs[label].values() if len(r) >= epoch]
            updates |= {record["updates"] for record in reached}
            if not reached:
                cells.append("")
                continue
            mean = statistics.fmean(record["success_rate"] for record in reached)
            count = "" if len(reached) == len(runs[label]) else f" ({len(reached)})"
            cells.append(f"{mean:.2f}{count}")
        shown = "/".join(str(u) for u in sorted(updates))  # differs only across budgets
        lines.append(f"| {epoch} | {shown} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="results folders of gcrl-bench run")
    parser.add_argument("--task", action="append", help="only these tasks (repeatable)")
    parser.add_argument("--every", type=int, default=1, help="show every k-th epoch and the last")
    parser.add_argument("--until", type=int, help="stop the table at this epoch")
    args = parser.parse_args()
    curves = load_curves(args.folders)
    if not curves:
        raise SystemExit(f"no run records under {', '.join(map(str, args.folders))}")
    for task in sorted(curves):
        if args.task and task not in args.task:
            continue
        print(f"\n### {task}: test success by epoch (mean over seeds)\n")
        print("\n".join(curve_table(curves[task], args.every, args.until)))


if __name__ == "__main__":
    main()
