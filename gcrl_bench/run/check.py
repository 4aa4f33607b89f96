"""`gcrl-bench check AGENT`: whether an agent keeps the two promises its records rest on, in
about a minute, before hours go into its runs:

- a run repeats itself under its seed, so `leaderboard verify` can replay it;
- a run stopped after its first epoch resumes to the records of one that was not stopped (the
  only path that calls `load_state_dict` and `load_buffer_state`).

Each check trains smoke runs in a temporary folder, through the runner a real run takes, and
compares their epoch records and then the states their episodes passed through (the checkpoint's
digest of them): records of failed episodes and no losses agree whatever the actions were. The
resume starts a new agent from the checkpoint on disk, in this process rather than a new one.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from gcrl_bench.run.records import MACHINE_FIELDS, RunFolder, differing_fields
from gcrl_bench.run.runner import run_one
from gcrl_bench.run.specs import RunSpec


@dataclass(frozen=True)
class Finding:
    task: str
    check: str
    problem: str | None  # None: the check passed

    def __str__(self) -> str:
        return f"{self.task}: {self.check}: {'ok' if self.problem is None else self.problem}"


class _StopAfterFirstEpoch(Exception):
    """Raised from the runner's progress events, as a kill would stop it."""


def check_agent(agent: str, tasks: tuple[str, ...], seed: int) -> Iterator[Finding]:
    """The findings of both checks on each task, as each is made."""
    for task in tasks:
        spec = RunSpec(agent=agent, task=task, seed=seed, budget="smoke")
        with tempfile.TemporaryDirectory(prefix="gcrl-bench-check-") as tmp:
            root = Path(tmp)
            first = _records(spec, root / "first")
            if isinstance(first, str):
                yield Finding(task, "a smoke run", first)
                continue
            yield Finding(
                task, "repeats under its seed", _compare(first, _records(spec, root / "again"))
            )
            resumed = _records(spec, root / "resumed", stop_after_first_epoch=True)
            yield Finding(
                task, "resumes after epoch 1 to the same records", _compare(first, resumed)
            )


@dataclass(frozen=True)
class _Run:
    records: list[dict]
    digests: list[str]  # after each epoch: the hash of every episode's states until then


def _records(spec: RunSpec, root: Path, stop_after_first_epoch: bool = False) -> _Run | str:
    """The run's epoch records and episode digests, or what stopped it."""
    folder = RunFolder(root, spec.task, spec.label, spec.seed)
    digests: dict[int, str] = {}

    def observe(event: dict, stop: bool) -> None:
        if event["kind"] == "epoch":  # sent once the epoch's checkpoint is on disk
            epoch = event["record"]["epoch"]
            digests[epoch] = folder.load_checkpoint()["trainer"]["episodes_digest"]
            if stop and epoch == 1:
                raise _StopAfterFirstEpoch

    if stop_after_first_epoch:
        try:
            run_one(spec, root, lambda event: observe(event, stop=True))
        except _StopAfterFirstEpoch:
            pass
        except Exception as error:
            return f"failed in its first epoch: {type(error).__name__}: {error}"
    try:
        run_one(spec, root, lambda event: observe(event, stop=False))
    except Exception as error:
        return f"failed: {type(error).__name__}: {error}"
    return _Run(folder.read_epochs(), [digests[epoch] for epoch in sorted(digests)])


def _compare(expected: _Run, got: _Run | str) -> str | None:
    """None where the records and the episodes agree, else the first difference."""
    if isinstance(got, str):
        return got
    if len(got.records) != len(expected.records):
        return f"{len(got.records)} epochs recorded, against {len(expected.records)}"
    for epoch, (a, b) in enumerate(zip(expected.records, got.records, strict=True), 1):
        if found := differing_fields(a, b, MACHINE_FIELDS):
            field, x, y = found[0]
            more = f" (and {len(found) - 1} more fields)" if len(found) > 1 else ""
            return f"differs at epoch {epoch}, {field}: {x!r} then {y!r}{more}"
    for epoch, (a, b) in enumerate(zip(expected.digests, got.digests, strict=True), 1):
        if a != b:
            return (
                f"the states its episodes passed through differ by epoch {epoch}, though the "
                "records agree: its actions do not repeat (an unseeded draw in act?)"
            )
    return None
