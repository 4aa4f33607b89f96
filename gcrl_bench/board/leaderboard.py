"""`gcrl-bench leaderboard build`: the leaderboard from the files in leaderboard/submissions/.

Submissions live in submissions/<track>/<name>.json, verification records (gcrl-bench
leaderboard verify --record) in verified/<track>/<name>.json. Each submission is validated first
(board.validation), and no run may be two submissions' (board.forensics); one invalid file stops
the build with every problem of every file. The board has one ranked table per track, scored by
the track's score (run.tracks): per task the mean over seeds with its Student-t interval, across
tasks rliable's IQM, mean, median and optimality gap with stratified-bootstrap intervals, ranked
by IQM, an entry that no replay verified (self-reported) below every verified one. Writes
README.md, plots/ (report.plots) and index.html (board.page), all deterministic: the same files
give the same board. Built-in agents without a submission on a listed track are named as pending
there, never given numbers.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcrl_bench.board.forensics import shared_runs
from gcrl_bench.board.page import page
from gcrl_bench.board.problems import grouped
from gcrl_bench.board.standings import (
    SELF_REPORTED,
    Board,
    Estimate,
    Row,
    TrackBoard,
    Verification,
    pending_note,
    shared_note,
    track_note,
)
from gcrl_bench.board.submission import SubmissionError, checkout_board, read_submission
from gcrl_bench.board.validation import claimed_builtin, validate
from gcrl_bench.board.verify import digest
from gcrl_bench.report import plots, scoring
from gcrl_bench.report.document import Reference
from gcrl_bench.report.plots import base_name
from gcrl_bench.report.tables import fmt, md_link, md_table, md_text, ranked
from gcrl_bench.run.plugins import builtin_agents
from gcrl_bench.run.records import RecordError, read_json, write_atomic
from gcrl_bench.run.tracks import LISTED, TRACKS, Track, run_score

BUILD_REPS = 2000  # bootstrap resamples per interval


class LeaderboardError(ValueError):
    """Submissions that cannot go on the leaderboard; the message lists every problem."""


@dataclass(frozen=True)
class Entry:
    """A valid submission and what the board knows of its verification."""

    document: dict
    verified: Verification | None


# -- reading ---------------------------------------------------------------------------------------
def load_entries(folder: Path) -> list[Entry]:
    """Every submission under folder/submissions/<track>/, all valid, with its verification; or
    a LeaderboardError with every problem of every file."""
    folder = Path(folder)
    if not (folder / "submissions").is_dir():  # a usage error, not a list of problems
        raise ValueError(
            f"{folder} is not a leaderboard folder (it has no submissions/ folder); give the "
            "leaderboard folder with --dir"
        )
    entries, problems = [], []
    for path in sorted((folder / "submissions").glob("*.json")):
        problems.append(f"{path}: in no track's folder; move it to submissions/<track>/")
    for path in sorted((folder / "submissions").glob("*/*.json")):
        try:
            document = read_submission(path)
        except SubmissionError as error:
            problems.append(str(error))
            continue
        found = grouped(validate(document))
        if isinstance(document, dict):
            if document.get("name") != path.stem:
                found.append(f"name: {document.get('name')!r}, but the file is {path.name}")
            if document.get("track") != path.parent.name:
                found.append(
                    f"track: {document.get('track')!r}, but the file is in submissions/"
                    f"{path.parent.name}/; put it in submissions/{document.get('track')}/"
                )
        problems += [f"{path}: {p}" for p in found]
        if not found:
            entries.append(Entry(document, verification(folder, path, document)))
    problems += shared_runs([entry.document for entry in entries])
    for record in sorted((folder / "verified").glob("*/*.json")):
        if not (folder / "submissions" / record.parent.name / record.name).exists():
            problems.append(
                f"{record}: verifies no submission (there is no submissions/"
                f"{record.parent.name}/{record.name}); delete it"
            )
    if problems:
        raise LeaderboardError(
            f"{len(problems)} problem(s) in {folder}; fix them (gcrl-bench "
            "leaderboard validate FILE) and build again:\n  " + "\n  ".join(problems)
        )
    return entries


def verification(folder: Path, path: Path, document: dict) -> Verification | None:
    """What verified/<track>/<name>.json confirms of this very file (its sha256): None if there
    is no such record, the file changed since, or a replayed run mismatched; a LeaderboardError
    if the record names runs or epochs the submission does not have."""
    record_path = folder / "verified" / document["track"] / f"{document['name']}.json"
    if not record_path.exists():
        return None
    try:
        advice = "replay the submission again (gcrl-bench leaderboard verify --record)"
        record = read_json(record_path, ("sha256", "runs", "versions"), advice)
    except RecordError as error:
        raise LeaderboardError(str(error)) from None
    if not isinstance(record["versions"], dict) or not record["versions"]:
        raise LeaderboardError(
            f"{record_path}: versions {record['versions']!r} names no package; {advice}"
        )
    runs = record["runs"]
    epochs_of = {(r["task"], r["seed"]): len(r["epoch_records"]) for r in document["runs"]}
    problems = _verification_problems(runs, epochs_of)
    named, this = record.get("submission"), f"{document['track']}/{document['name']}.json"
    if named is not None and named != this:
        problems.append(f"submission: {named!r}, not {this!r}")
    if problems:
        raise LeaderboardError(
            f"{record_path} is not a verification of {path}; replay it again (gcrl-bench "
            "leaderboard verify --record):\n  " + "\n  ".join(problems)
        )
    if record["sha256"] != digest(path) or not runs or not all(r["matches"] for r in runs):
        return None
    versions = record["versions"]
    setup = ", ".join(f"{name} {versions.get(name)}" for name in ("torch", "mujoco", "numpy"))
    cpu = record.get("cpu")  # older records did not say
    if isinstance(cpu, dict) and cpu.get("kernels"):
        setup += f", {cpu['kernels']} kernels"
    code = record.get("code")  # nor this
    if isinstance(code, dict) and isinstance(code.get("commit"), str):
        setup += f", gcrl-bench {code['commit'][:7]}"
    tolerant = sum(r.get("check") == "tolerance" for r in runs)  # older records: exact
    if tolerant:
        setup += f"; {tolerant} of {len(runs)} checked within tolerances, not exactly"
    return Verification(
        runs=len(runs),
        total_runs=len(document["runs"]),
        epochs=min(r["epochs"] for r in runs),
        total_epochs=max(epochs_of.values()),
        setup=setup,
        exact=not tolerant,
    )


def _verification_problems(runs: object, epochs_of: dict[tuple[str, int], int]) -> list[str]:
    """A verification record's runs: each a run of the submission, once, replayed for at least
    one of its epochs and at most all of them."""
    if not isinstance(runs, list) or not all(isinstance(r, dict) for r in runs):
        return ["runs: not a list of replayed runs"]
    problems, seen = [], set()
    for i, run in enumerate(runs):
        key = (run.get("task"), run.get("seed"))
        epochs = run.get("epochs")
        if not (isinstance(key[0], str) and isinstance(key[1], int)):
            problems.append(f"runs[{i}]: task {key[0]!r}, seed {key[1]!r} is no task and seed")
            continue
        if key not in epochs_of:
            problems.append(f"runs[{i}]: {key[0]} seed {key[1]} is no run of the submission")
        elif key in seen:
            problems.append(f"runs[{i}]: {key[0]} seed {key[1]} is listed twice")
        elif not (isinstance(epochs, int) and 1 <= epochs <= epochs_of[key]):
            problems.append(
                f"runs[{i}].epochs: {epochs!r}, but the run has epochs 1 to {epochs_of[key]}"
            )
        if not isinstance(run.get("matches"), bool):
            problems.append(f"runs[{i}].matches: {run.get('matches')!r}, not true or false")
        if run.get("check", "exact") not in ("exact", "tolerance"):
            problems.append(f"runs[{i}].check: {run.get('check')!r}, not exact or tolerance")
        seen.add(key)
    return problems


def pending_builtins(documents: Sequence[dict]) -> tuple[str, ...]:
    """The built-in agents (gcrl-bench's entry points) that no submission is named for."""
    submitted = {claimed_builtin(d["name"]) for d in documents}
    return tuple(name for name in builtin_agents() if name not in submitted)


# -- the numbers -----------------------------------------------------------------------------------
def track_scores(
    documents: Sequence[dict], track: Track
) -> dict[tuple[str, str], dict[int, float]]:
    """{(task, submission name): {seed: the run's score on the track}}."""
    scores: dict[tuple[str, str], dict[int, float]] = {}
    for document in documents:
        for run in document["runs"]:
            score = run_score(track, run["success_curve"])
            scores.setdefault((run["task"], document["name"]), {})[run["seed"]] = score
    return scores


def _bias(document: dict, task: str, key: str) -> float:
    return scoring.mean_or_nan([r[key] for r in document["runs"] if r["task"] == task])


def compute(
    entries: Sequence[Entry], reps: int = BUILD_REPS, seed: int = scoring.BOOTSTRAP_SEED
) -> Board:
    """The ranked tables of the leaderboard; every entry must be valid (load_entries)."""
    named = {e.document["track"] for e in entries}
    shown = [*LISTED, *(name for name in TRACKS if name in named and name not in LISTED)]
    boards = []
    for name in shown:
        track = TRACKS[name]
        own = [e for e in entries if e.document["track"] == name]
        boards.append(
            TrackBoard(track, _rows(own, track, reps, seed), pending_builtins(_docs(own)))
        )
    boards.sort(key=lambda tb: not tb.rows)  # the tracks with submissions first
    return Board(tuple(boards), reps, seed)


def _docs(entries: Sequence[Entry]) -> list[dict]:
    return [e.document for e in entries]


def _rows(entries: Sequence[Entry], track: Track, reps: int, seed: int) -> tuple[Row, ...]:
    if not entries:
        return ()
    table = scoring.final_scores(track_scores(_docs(entries), track))  # every task is there
    points, intervals = scoring.aggregate_intervals(table.scores, reps, seed)
    by_name = {e.document["name"]: e for e in entries}
    # a self-reported entry never ranks above a verified one: its numbers are only its word
    order = sorted(ranked(list(by_name), points), key=lambda name: by_name[name].verified is None)
    return tuple(
        _row(rank, by_name[name], track, table, points, intervals)
        for rank, name in enumerate(order, 1)
    )


def _row(
    rank: int,
    entry: Entry,
    track: Track,
    table: scoring.ScoreTable,
    points: dict,
    intervals: dict,
) -> Row:
    document, name = entry.document, entry.document["name"]
    aggregates = {
        metric: Estimate(
            float(points[name][m]), float(intervals[name][0, m]), float(intervals[name][1, m])
        )
        for m, metric in enumerate(scoring.METRICS)
    }
    per_task = {}
    for task in table.tasks:
        interval = scoring.seed_interval(
            [run_score(track, r["success_curve"]) for r in document["runs"] if r["task"] == task]
        )
        per_task[task] = Estimate(interval.mean, interval.low, interval.high)
    return Row(
        rank=rank,
        name=name,
        label=document["label"],
        agent=document["agent"],
        authors=tuple(document["authors"]),
        link=document["link"],
        description=document["description"],
        seeds=len(table.seeds[name]),
        aggregates=aggregates,
        tasks=per_task,
        isb=scoring.mean_or_nan([_bias(document, t, "isb") for t in table.tasks]),
        tsb=scoring.mean_or_nan([_bias(document, t, "tsb") for t in table.tasks]),
        verified=entry.verified,
    )


# -- the plots -------------------------------------------------------------------------------------
def draw_plots(
    entries: Sequence[Entry], board: TrackBoard, folder: Path, reps: int, seed: int
) -> list[Path]:
    """rliable's interval estimates and performance profiles of one track's submissions."""
    if not board.rows:
        return []
    own = [e.document for e in entries if e.document["track"] == board.track.name]
    table = scoring.final_scores(track_scores(own, board.track))
    order = [row.name for row in board.rows]
    styles = plots.agent_styles(order)
    points = {
        r.name: np.array([r.aggregates[m].value for m in scoring.METRICS]) for r in board.rows
    }
    intervals = {
        r.name: np.array(
            [
                [r.aggregates[m].low for m in scoring.METRICS],
                [r.aggregates[m].high for m in scoring.METRICS],
            ]
        )
        for r in board.rows
    }
    profiles, bands = scoring.performance_profiles(table.scores, reps, seed)
    score = board.track.score_label
    return [
        plots.plot_aggregates(
            points,
            intervals,
            scoring.METRICS,
            order,
            styles,
            folder / board.plot("aggregates"),
            xlabel=score,
        ),
        plots.plot_profiles(
            scoring.TAUS,
            profiles,
            bands,
            styles,
            folder / board.plot("profiles"),
            xlabel=score,
            order=order,
        ),
    ]


# -- Markdown --------------------------------------------------------------------------------------
def markdown(board: Board) -> str:
    md = [
        "# gcrl-bench leaderboard",
        "",
        "Generated by `gcrl-bench leaderboard build` from the files in `submissions/`; do not edit "
        "by hand. The same tables, sortable: [index.html](index.html). How to submit: "
        "[docs/writing-an-agent.md](../docs/writing-an-agent.md). How to read the tables: "
        "[below](#how-to-read-the-tables).",
        "",
    ]
    for track_board in board.tracks:
        md += _track_section(track_board, board)
    md += ["## How to read the tables", "", shared_note(board.reps, board.seed), ""]
    return "\n".join(md).rstrip() + "\n"


def _track_section(tb: TrackBoard, board: Board) -> list[str]:
    md = [f"## Track: {tb.track.name}", "", track_note(tb), ""]
    if not tb.rows:
        md += ["No submissions yet.", ""]
    else:
        header = [
            "rank",
            "agent",
            *scoring.METRICS,
            "ISB",
            "TSB",
            *tb.track.tasks,
            "seeds",
            "verified",
        ]
        rows = [
            [
                str(r.rank),
                md_link(r.name, r.link),
                *(str(r.aggregates[m]) for m in scoring.METRICS),
                fmt(r.isb),
                fmt(r.tsb),
                *(str(r.tasks[t]) for t in tb.track.tasks),
                str(r.seeds),
                r.verified_cell,
            ]
            for r in tb.rows
        ]
        md += [*md_table(header, rows), ""]
        md += [f"![{tb.track.name} {kind}]({tb.plot(kind)})" for kind in ("aggregates", "profiles")]
        md += ["", *_details(tb), ""]
    if tb.pending:
        md += [pending_note(tb), ""]
    return md


def _details(tb: TrackBoard) -> list[str]:
    rows = [
        [
            md_text(r.name),
            md_text(r.label),
            md_text(r.agent),
            md_text(", ".join(r.authors)),
            md_text(r.description),
            md_text(str(r.verified) if r.verified else SELF_REPORTED),
        ]
        for r in tb.rows
    ]
    return md_table(["agent", "label", "--agent", "authors", "description", "verified"], rows)


# -- building --------------------------------------------------------------------------------------
def build(
    folder: Path, reps: int = BUILD_REPS, seed: int = scoring.BOOTSTRAP_SEED, draw: bool = True
) -> list[Path]:
    """Writes folder/README.md and folder/index.html, and folder/plots/ when there are
    submissions and `draw`; returns the paths written. Each file is written atomically, only
    inside `folder`, and only once every submission has been read and every page made: a
    problem leaves the board as it was."""
    if reps < 1:
        raise ValueError(f"--reps {reps}: the bootstrap needs at least 1 resample (2000 default)")
    folder = Path(folder)
    entries = load_entries(folder)
    _check_plots_folder(folder)
    board = compute(entries, reps, seed)
    pages = {"README.md": markdown(board).encode(), "index.html": page(board).encode()}
    written = []
    for name, data in pages.items():
        write_atomic(folder / name, data)
        written.append(folder / name)
    for tb in board.tracks:
        if not tb.rows:
            for kind in ("aggregates", "profiles"):
                stale = folder / tb.plot(kind)
                if stale.is_file() and not stale.is_symlink():  # no submission: no stale plot
                    stale.unlink()
        elif draw:
            # drawn aside, then each moved into place whole: a reader never sees half a plot
            with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as drawn:
                for path in draw_plots(entries, tb, Path(drawn), reps, seed):
                    target = folder / path.relative_to(drawn)
                    write_atomic(target, path.read_bytes())
                    written.append(target)
    return written


def _check_plots_folder(folder: Path) -> None:
    """plots/ is a folder of the board's own: a link would take the plots, and their removal,
    out of it."""
    plots = folder / "plots"
    if plots.is_symlink() or (plots.exists() and not plots.is_dir()):
        what = f"a link to {plots.resolve()}" if plots.is_symlink() else "not a folder"
        raise ValueError(
            f"{plots} is {what}; build writes only inside {folder}: replace it with a folder "
            "(or remove it, and build makes one)"
        )


# -- the board's runs as a report's reference ------------------------------------------------------
def reference_runs(name: str, track: Track | None) -> Reference | str:
    """The checkout board's submission of built-in `name` on `track`, as the report's Reference;
    or a str that says why there is none."""
    board = checkout_board()
    if track is None:
        return "its runs are of no track's budget, so the board has no runs to compare with"
    if board is None:
        return "this gcrl-bench is no checkout of the repository, so it has no leaderboard"
    for path in sorted((board / "submissions" / track.name).glob("*.json")):
        try:
            document = read_submission(path)
            if base_name(document["name"]) != name or document["track"] != track.name:
                continue
            scores: dict[tuple[str, str], dict[int, float]] = {}
            for run in document["runs"]:
                key = (run["task"], f"{document['name']} (board)")
                scores.setdefault(key, {})[run["seed"]] = run_score(track, run["success_curve"])
        except (SubmissionError, KeyError, TypeError):  # not the board's to vouch for
            continue
        return Reference(f"{document['name']} (board)", scores)
    return f"the board has no {name} runs on track {track.name}"
