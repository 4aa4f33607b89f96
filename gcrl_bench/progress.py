"""Live progress of many runs: one line per active run and an overall bar (rich)."""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from gcrl_bench.runner import Event


class ProgressDisplay:
    """Consumes run events; use as a context manager around `run_many`."""

    def __init__(self, total_epochs: int, console: Console | None = None):
        self.console = console or Console(stderr=True)
        self.progress = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"), TimeElapsedColumn(),
            console=self.console, transient=False,
        )  # fmt: skip
        self.overall = self.progress.add_task("all runs", total=total_epochs, status="")
        self.lines: dict[str, int] = {}

    def __enter__(self) -> ProgressDisplay:
        self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.stop()

    def __call__(self, event: Event) -> None:
        run, kind = event["run"], event["kind"]
        if kind == "start":
            self.lines[run] = self.progress.add_task(
                run,
                total=event["epochs"],
                completed=event["done"],
                status="resumed" if event["done"] else "",
            )
            self.progress.advance(self.overall, event["done"])
        elif kind == "epoch":
            record = event["record"]
            status = f"success {record['success_rate']:.2f}  steps {record['env_steps']:,}"
            self.progress.update(self.lines[run], advance=1, status=status)
            self.progress.advance(self.overall)
        elif kind == "skip":
            self.progress.advance(self.overall, event["final"]["epochs"])
            self.console.print(f"{run}: finished earlier, skipped")
        elif kind == "done":
            final = event["final"]
            self.progress.remove_task(self.lines.pop(run))
            self.console.print(
                f"{run}: success {final['success_rate']:.2f} after {final['epochs']} epochs, "
                f"{final['wall_time'] / 60:.1f} min"
            )
        elif kind == "error":
            if run in self.lines:
                self.progress.remove_task(self.lines.pop(run))
            self.console.print(f"[red]{run}: failed: {event['error']}")
