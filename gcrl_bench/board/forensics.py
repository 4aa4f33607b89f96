"""The few checks of how a submission's numbers came about that earn their keep: each catches, at
no cost, a mistake that would mislead the board. They prove nothing: whoever knows them can pass
them, and only a replay (board.verify) settles whether the records are true, which is why the
board marks an entry no replay verified as self-reported, below every verified one.
"""

from __future__ import annotations

import json
import math
from typing import Any

from gcrl_bench.board.problems import Problem


def forensic_problems(runs: list) -> list[Problem]:
    """The checks of one submission's runs."""
    problems = copy_problems(runs)
    for i, run in enumerate(runs):
        records = run.get("epoch_records") if isinstance(run, dict) else None
        if isinstance(records, list):
            problems += wall_time_problems(f"runs[{i}]", records)
    return problems


# Catches one run's records under two seeds or tasks (a seed's folder copied): counted twice, a
# run would narrow the board's intervals. Exact copies only; a copy with noise added is replay's.
def copy_problems(runs: list) -> list[Problem]:
    """Each run whose biases and losses are an earlier run's, epoch for epoch."""
    problems, first = [], {}
    for i, run in enumerate(runs):
        numbers = measured(run)
        j = i if numbers is None else first.setdefault(numbers, i)
        where = [(r.get("task"), r.get("seed")) for r in (runs[j], run)]
        if where[0] != where[1]:  # j == i, or one run twice as one task and seed: coverage says
            task, seed = where[0]
            problems.append(
                Problem(
                    f"runs[{i}].epoch_records",
                    f"the biases and losses of runs[{j}] ({task} seed {seed!r}), epoch for epoch: "
                    "one run's records under two seeds or tasks; submit each run's own records",
                )
            )
    return problems


# Catches one run submitted under two names (a submission copied, renamed, resubmitted): the
# board would rank one agent's runs twice.
def shared_runs(documents: list[dict]) -> list[str]:
    """Valid submissions of one track that hold the same run: one line per pair of files."""
    first: dict[tuple[str, str], dict] = {}
    shared: dict[tuple[str, str], list[str]] = {}
    for document in documents:
        for run in document["runs"]:
            numbers = measured(run)
            if numbers is None:
                continue
            owner = first.setdefault((document["track"], numbers), document)
            if owner is not document:  # within one submission, copy_problems says
                pair = (_file(owner), _file(document))
                shared.setdefault(pair, []).append(f"{run['task']} seed {run['seed']}")
    return [
        f"{one} and {other} hold the same records in {len(runs)} run(s) ({', '.join(runs[:3])}"
        f"{', ...' if len(runs) > 3 else ''}); a run is one submission's: keep them in one"
        for (one, other), runs in shared.items()
    ]


def measured(run: Any) -> str | None:
    """A run's biases and losses in every epoch, as one text (the order of keys aside); None for a
    run that measured no fraction (no Q function, losses of 0), which honest runs can share."""
    records = run.get("epoch_records") if isinstance(run, dict) else None
    if not isinstance(records, list):
        return None
    measures = [
        {key: record.get(key) for key in ("bias", "train")}
        for record in records
        if isinstance(record, dict)
    ]
    values = [
        value
        for measure in measures
        for group in measure.values()
        if isinstance(group, dict)
        for value in group.values()
    ]
    if not any(_is_number(v) and not float(v).is_integer() for v in values):
        return None
    return json.dumps(measures, sort_keys=True, default=repr)


# Catches an impossible clock: an epoch no later than the one before made its env steps in no
# time, as no simulator does (a resume that restarted the clock, a record edited by hand).
def wall_time_problems(at: str, records: list) -> list[Problem]:
    """The first epoch whose wall time does not grow: it counts the seconds since the run began."""
    times = [record.get("wall_time") if isinstance(record, dict) else None for record in records]
    for k in range(1, len(times)):
        before, now = times[k - 1], times[k]
        if _is_number(before) and _is_number(now) and now <= before:
            return [
                Problem(
                    f"{at}.epoch_records[{k}].wall_time",
                    f"{now!r}, no later than epoch {k}'s {before!r}; a wall time is the seconds "
                    "since the run began, resumed parts added, so each epoch's is later",
                )
            ]
    return []


def _file(document: dict) -> str:
    return f"submissions/{document['track']}/{document['name']}.json"


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
