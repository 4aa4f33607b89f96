"""`gcrl-bench report`: the tables and plots of a results folder; `run` writes one the same way."""

from __future__ import annotations

import argparse
from pathlib import Path

from gcrl_bench.cli.common import Verb, declare
from gcrl_bench.run.records import stray_folders


def add_report_verb(verbs) -> None:
    report = verbs.add_parser("report", help="tables and plots from a results folder")
    report.add_argument("results", help="a results folder written by gcrl-bench run")
    add_reference_option(report)
    declare(report, Verb(report_results))


def add_reference_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--reference",
        metavar="AGENT",
        help="the report's probability of improvement compares every agent with this one (a "
        "label such as mher-n3, or an agent such as br-mher); default: br-mher where the "
        "results have it, else her, else the first by name; an agent alone is "
        "compared with the board's runs of the reference on the results' track",
    )


def report_results(args: argparse.Namespace) -> int:
    advice = "give the --out folder of a gcrl-bench run"
    if not args.results.strip():
        raise ValueError(f"the results folder is empty; {advice}")
    if not Path(args.results).exists():
        raise ValueError(f"{args.results} does not exist; {advice}")
    return write_report(Path(args.results), args.reference)


def write_report(root: Path, reference: str | None = None) -> int:
    """Writes the report; 1 if runs with bad records were left out of it (listed)."""
    # these import matplotlib, scipy and rliable: a second or two, for this verb alone
    from gcrl_bench.board.leaderboard import reference_runs
    from gcrl_bench.report.document import load_results, render_report

    results = load_results(root)
    print(f"report: {render_report(results, reference=reference, board=reference_runs)}")
    for stray in stray_folders(root):
        print(f"left out, not a run folder (runs/TASK/AGENT/seedN): {stray}")
    for bad in results.bad:
        print(f"left out, bad records: {bad.task} {bad.agent} seed {bad.seed}: {bad.problem}")
    return 1 if results.bad else 0
