"""Whether `run` may write its results into the --out folder it was given."""

from __future__ import annotations

import os
from pathlib import Path

from gcrl_bench.cli.common import nearest_folder
from gcrl_bench.envs import TASKS
from gcrl_bench.run.records import FORMAT, MARKER, run_folders


def check_out(text: str) -> Path:
    """The --out folder, if gcrl-bench may write there: new, empty, or a results folder."""
    if not text.strip():
        raise ValueError("--out is empty; give the results folder, such as --out results")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {text}: a file, not a folder; give a results folder")
    if out.is_dir():
        _check_results_folder(out, text)
        place = out
    else:
        place = nearest_folder(out)
    if not os.access(place, os.W_OK | os.X_OK):
        raise ValueError(f"--out {text}: {place} is not writable; give a folder you can write to")
    return out


def _check_results_folder(out: Path, text: str) -> None:
    """An existing --out: a results folder (its marker says so), or one with nothing to lose."""
    if (out / MARKER).exists():
        return
    # the marker's temp file: another command is writing the marker this moment
    others = sorted(
        p.name
        for p in out.iterdir()
        if p.name not in (MARKER, "runs") and not p.name.startswith(f".{MARKER}.")
    )
    if others and run_folders(out):  # a report beside runs
        raise ValueError(
            f"--out {text}: holds gcrl-bench runs, but not their marker {MARKER}; if it is a "
            f'results folder, write {{"format": {FORMAT}}} into {out / MARKER} to go on with it'
        )
    if others:
        raise ValueError(
            f"--out {text}: a folder holding other files ({', '.join(others[:3])}), not a "
            "results folder; give a new or empty folder, or the --out of an earlier run"
        )
    if foreign := _foreign_runs(out / "runs"):
        raise ValueError(
            f"--out {text}: its runs/ holds {', '.join(foreign[:3])}, which are no tasks' "
            "runs (runs/TASK/AGENT/seedN), so it is no results folder; give a new or empty "
            "folder, or the --out of an earlier run"
        )


def _foreign_runs(runs: Path) -> list[str]:
    """What runs/ holds other than task folders (another tool's runs/, a TensorBoard log's)."""
    if not runs.is_dir():
        return []
    tasks = {spec.name for spec in TASKS}
    return sorted(p.name for p in runs.iterdir() if not (p.is_dir() and p.name in tasks))
