"""Progress of many runs: a live display on a terminal, one plain line per event elsewhere.

On a terminal (rich): one bar per active run and an overall bar with an ETA. Elsewhere (nohup, a
pipe, a CI log, where a live display would print nothing until the end): one line per started,
finished epoch, finished, skipped or failed run, each naming its run and the overall count.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from gcrl_bench.run.runner import Event


def count(n: int, noun: str) -> str:
    """'1 run', '2 runs'."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def format_duration(seconds: float) -> str:
    """'under a minute', '12 min' or '3.4 h'."""
    minutes = seconds / 60
    if minutes < 1:
        return "under a minute"
    if minutes < 120:
        return f"{minutes:.0f} min"
    return f"{minutes / 60:.1f} h"


class EpochClock:
    """ETA of the epochs left, from the plan's pace and the pace measured since the display
    started, blended by the share of the epochs to train that have been measured.

    The first epochs of runs that train side by side end together, so a pace from them alone is
    far off (twice the plan's with two jobs, after the first epoch): the plan's estimate carries
    the ETA until measured epochs outweigh it. Epochs found on disk (resumed or skipped runs)
    count as done but neither towards the pace nor among those to train.
    """

    def __init__(
        self,
        total: int,
        clock: Callable[[], float] = time.monotonic,
        planned_pace: float | None = None,
    ):
        self.total, self.clock = total, clock
        self.planned_pace = planned_pace  # the plan's seconds per epoch, all jobs together
        self.start = clock()
        self.done = 0  # epochs done, those found on disk included
        self.trained = 0  # epochs trained since the start
        self.found_on_disk = 0

    def found(self, epochs: int) -> None:
        self.done += epochs
        self.found_on_disk += epochs

    def trained_one(self) -> None:
        self.done += 1
        self.trained += 1

    def pace(self) -> float | None:
        """Seconds per epoch, all jobs together: measured, the plan's, or a blend of both."""
        if self.trained == 0:
            return self.planned_pace
        measured = (self.clock() - self.start) / self.trained
        if self.planned_pace is None:
            return measured
        weight = min(1.0, self.trained / max(1, self.total - self.found_on_disk))
        return weight * measured + (1.0 - weight) * self.planned_pace

    def eta(self) -> str:
        left = max(0, self.total - self.done)
        if left == 0:
            return "none left"
        pace = self.pace()
        if pace is None:
            return "ETA after the first epoch"
        return f"ETA {format_duration(pace * left)}" + (" (the plan's)" if not self.trained else "")


class ProgressDisplay:
    """Consumes run events; use as a context manager around `run_many`."""

    def __init__(
        self,
        total_epochs: int,
        console: Console | None = None,
        total_runs: int | None = None,
        clock: Callable[[], float] = time.monotonic,
        planned_pace: float | None = None,
    ):
        self.console = console or Console(stderr=True)
        self.live = self.console.is_terminal
        self.epochs = EpochClock(total_epochs, clock, planned_pace)
        self.total_runs, self.runs_ended = total_runs, 0
        self.progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"),
            TimeElapsedColumn(),
            console=self.console,
            transient=False,
        )
        self.overall = self.progress.add_task("all runs", total=total_epochs, status="")
        self.lines: dict[str, int] = {}  # run -> its bar
        self.run_epochs: dict[str, int] = {}  # run -> its budget's epochs

    def __enter__(self) -> ProgressDisplay:
        if self.live:
            self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.live:
            self.progress.stop()

    def __call__(self, event: Event) -> None:
        run, kind = event["run"], event["kind"]
        if kind == "start":
            self._start(run, event["epochs"], event["done"])
        elif kind == "epoch":
            self._epoch(run, event["record"])
        elif kind == "skip":
            self.epochs.found(event["final"]["epochs"])
            self.progress.advance(self.overall, event["final"]["epochs"])
            self._ended(f"{run}: finished earlier, skipped")
        elif kind == "done":
            final = event["final"]
            self._drop_line(run)
            epochs = count(final["epochs"], "epoch")
            self._ended(
                f"{run}: success {final['success_rate']:.2f} after {epochs}, "
                f"{final['wall_time'] / 60:.1f} min"
            )
        elif kind == "error":
            self._drop_line(run)
            self._ended(f"{run}: failed: {event['error']}", style="red")
        elif kind == "busy":  # another process trains it: nothing of it is ours to count
            self._ended(event["message"], style="yellow")
        self.progress.update(self.overall, status=self.epochs.eta())

    def _start(self, run: str, epochs: int, done: int) -> None:
        self.epochs.found(done)
        self.run_epochs[run] = epochs
        self.lines[run] = self.progress.add_task(
            run, total=epochs, completed=done, status="resumed" if done else ""
        )
        self.progress.advance(self.overall, done)
        if not self.live:
            started = f"resumed after epoch {done} of {epochs}" if done else f"{epochs} epochs"
            self._print(f"{run}: started, {started}")

    def _epoch(self, run: str, record: dict) -> None:
        self.epochs.trained_one()
        status = f"success {record['success_rate']:.2f}  steps {record['env_steps']:,}"
        self.progress.update(self.lines[run], advance=1, status=status)
        self.progress.advance(self.overall)
        if not self.live:
            self._print(
                f"{run}: epoch {record['epoch']}/{self.run_epochs[run]}, success "
                f"{record['success_rate']:.2f}, {record['env_steps']:,} env steps, "
                f"{record['wall_time'] / 60:.1f} min so far; all runs: {self.epochs.done}/"
                f"{self.epochs.total} epochs, {self.epochs.eta()}"
            )

    def _ended(self, line: str, style: str | None = None) -> None:
        self.runs_ended += 1
        if self.total_runs is not None:
            line += f" (runs ended: {self.runs_ended} of {self.total_runs})"
        self._print(line, style)

    def _drop_line(self, run: str) -> None:
        if run in self.lines:
            self.progress.remove_task(self.lines.pop(run))

    def _print(self, line: str, style: str | None = None) -> None:
        # no markup (a label may hold brackets) and no wrapping at a log's assumed 80 columns
        self.console.print(line, style=style, markup=False, highlight=False, soft_wrap=True)
