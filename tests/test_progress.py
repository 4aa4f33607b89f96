"""Progress output: a live display on a terminal, plain lines in logs and pipes."""

from __future__ import annotations

import io
import os

import pytest
from conftest import says
from rich.console import Console

from gcrl_bench.cli.main import main
from gcrl_bench.run.progress import EpochClock, ProgressDisplay, format_duration

RUN = "her on FetchReach, seed 111"
OTHER = "mher-n3 on SawyerReachXYZ, seed 222"


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _record(epoch: int, success: float) -> dict:
    return {"epoch": epoch, "success_rate": success, "env_steps": 1000 * epoch, "wall_time": 60.0}


def _events(clock: FakeClock) -> list[tuple[float, dict]]:
    """(time, event): one run trained for 2 epochs, one skipped, one failing."""
    final = {"success_rate": 1.0, "epochs": 2, "wall_time": 90.0}
    return [
        (0.0, {"kind": "start", "run": RUN, "epochs": 2, "done": 0}),
        (120.0, {"kind": "epoch", "run": RUN, "record": _record(1, 0.5)}),
        (240.0, {"kind": "epoch", "run": RUN, "record": _record(2, 1.0)}),
        (240.0, {"kind": "done", "run": RUN, "final": final}),
        (240.0, {"kind": "skip", "run": OTHER, "final": final}),
        (241.0, {"kind": "error", "run": "wgcsl on FetchReach, seed 1", "error": "no [disk]"}),
    ]


def _show(console: Console) -> str:
    clock = FakeClock()
    with ProgressDisplay(8, console, total_runs=3, clock=clock) as display:
        for now, event in _events(clock):
            clock.now = now
            display(event)
    return console.file.getvalue()


def test_a_log_gets_one_plain_line_per_epoch_and_run():
    console = Console(file=io.StringIO(), force_terminal=False, width=80)
    lines = _show(console).splitlines()
    assert lines == [
        f"{RUN}: started, 2 epochs",
        f"{RUN}: epoch 1/2, success 0.50, 1,000 env steps, 1.0 min so far; all runs: 1/8 epochs, "
        "ETA 14 min",  # 7 epochs left at 2 min an epoch
        f"{RUN}: epoch 2/2, success 1.00, 2,000 env steps, 1.0 min so far; all runs: 2/8 epochs, "
        "ETA 12 min",
        f"{RUN}: success 1.00 after 2 epochs, 1.5 min (runs ended: 1 of 3)",
        f"{OTHER}: finished earlier, skipped (runs ended: 2 of 3)",
        "wgcsl on FetchReach, seed 1: failed: no [disk] (runs ended: 3 of 3)",
    ]  # one line each, however long (no wrapping at 80 columns), no escape codes


def test_a_terminal_gets_the_live_display_with_an_eta():
    console = Console(file=io.StringIO(), force_terminal=True, width=160)
    shown = _show(console)
    assert "\x1b[" in shown  # drawn live
    assert "ETA 8 min" in shown  # the overall bar after the skip: 4 epochs left, 2 min each
    assert f"{RUN}: success 1.00 after 2 epochs" in shown
    assert f"{RUN}: epoch 1/2" not in shown  # the bars show the epochs


def test_the_eta_counts_only_epochs_trained_here():
    console = Console(file=io.StringIO(), force_terminal=False)
    clock = FakeClock()
    display = ProgressDisplay(10, console, clock=clock)
    display({"kind": "start", "run": RUN, "epochs": 10, "done": 8})  # resumed: 8 on disk
    says(console.file.getvalue(), RUN, "resumed", "epoch 8 of 10")
    clock.now = 30.0
    display({"kind": "epoch", "run": RUN, "record": _record(9, 0.9)})
    assert console.file.getvalue().rstrip().endswith("9/10 epochs, ETA under a minute")
    display({"kind": "epoch", "run": RUN, "record": _record(10, 0.9)})
    assert console.file.getvalue().rstrip().endswith("10/10 epochs, none left")


def test_an_early_eta_leans_on_the_plan_until_measured_epochs_outweigh_it():
    # the plan: 36 epochs at 60 s each, all jobs together (36 min); two jobs end their first
    # epochs together, so the first one alone measures 120 s an epoch
    clock = FakeClock()
    eta = EpochClock(36, clock, planned_pace=60.0)
    assert eta.eta() == "ETA 36 min (the plan's)"  # nothing measured: the plan
    clock.now = 120.0
    eta.trained_one()
    # 1 of 36 measured: 1/36 * 120 + 35/36 * 60 = 61.7 s an epoch, 35 left: 36 min, not 70
    assert eta.pace() == pytest.approx(120 / 36 + 60 * 35 / 36)
    assert eta.eta() == "ETA 36 min"
    clock.now = 18 * 90.0  # half trained, at 90 s an epoch: the two weigh the same
    for _ in range(17):
        eta.trained_one()
    assert eta.pace() == pytest.approx(0.5 * 90 + 0.5 * 60)
    without_plan = EpochClock(36, clock)  # the measured pace alone where there is no plan
    assert without_plan.eta() == "ETA after the first epoch"


def test_durations_read_as_words():
    assert format_duration(59) == "under a minute"
    assert format_duration(600) == "10 min"
    assert format_duration(3 * 3600) == "3.0 h"


def test_a_run_to_a_pipe_prints_its_plan_and_epochs(tmp_path, capsys, monkeypatch):
    def run_many(specs, root, jobs, report, *backend):  # the runner's events, no training
        final = {"success_rate": 1.0, "epochs": 1, "wall_time": 3.0}
        for spec in specs:
            report({"kind": "start", "run": spec.describe(), "epochs": 1, "done": 0})
            report({"kind": "epoch", "run": spec.describe(), "record": _record(1, 1.0)})
            report({"kind": "done", "run": spec.describe(), "final": final})
        return [final for _ in specs]

    monkeypatch.setattr("gcrl_bench.run.schedule.run_many", run_many)
    out = str(tmp_path / "results")
    args = ["run", "--task", "GridEmpty25", "--seed", "1", "--budget", "smoke", "--out", out]
    assert main([*args, "--no-report"]) == 0
    printed = capsys.readouterr()  # pytest's stderr is no terminal
    threads = os.cpu_count()
    plan = "plan: 1 run (1 agent x 1 task x 1 seed), budget smoke, 1 job at a time, "
    assert f"{plan}{threads} torch thread{'s' if threads > 1 else ''} each; " in printed.out
    says(printed.out, "under a minute", "2-core machine")
    label = "her on GridEmpty25, seed 1"
    assert f"{label}: epoch 1/1, success 1.00, 1,000 env steps" in printed.err
    assert f"{label}: success 1.00 after 1 epoch, 0.1 min (runs ended: 1 of 1)" in printed.err
