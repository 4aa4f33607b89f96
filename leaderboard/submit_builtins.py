"""Submits the built-in agents' runs of one results folder to one track, each under its label:

    gcrl-bench run --agent all --task quick --budget quick --seeds 5 --jobs 2 --out RESULTS
    python leaderboard/submit_builtins.py RESULTS quick [LABEL ...]

(the labels given, else every built-in label in RESULTS), then `gcrl-bench leaderboard build`.
Each entry links the paper that defines its agent and is described by the first line of the
agent's docstring; the agents are gcrl-bench's entry points.
"""

import subprocess
import sys
from pathlib import Path

from gcrl_bench.report.plots import base_name
from gcrl_bench.run.plugins import builtin_agents, builtin_entry_points, describe

AUTHORS = "gcrl-bench (built-in baseline)"


def main(results: Path, track: str, chosen: list[str]) -> None:
    agents, entries = builtin_agents(), builtin_entry_points()
    labels = sorted({folder.name for folder in results.glob("runs/*/*") if folder.is_dir()})
    if missing := sorted(set(chosen) - set(labels)):
        sys.exit(f"{results} has no runs labelled {', '.join(missing)}; it has {', '.join(labels)}")
    labels = chosen or labels
    cli = Path(sys.executable).with_name("gcrl-bench")
    for label in labels:
        name = base_name(label)
        if name not in agents:
            continue
        submit = [cli, "submit", results, "--track", track, "--agent", label, "--name", label]
        submit += ["--authors", AUTHORS, "--link", agents[name].paper, "--force"]
        subprocess.run([*map(str, submit), "--description", describe(entries[name])], check=True)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit("usage: python leaderboard/submit_builtins.py RESULTS TRACK [LABEL ...]")
    main(Path(sys.argv[1]), sys.argv[2], sys.argv[3:])
