"""`gcrl-bench leaderboard build`: the leaderboard from every file in leaderboard/submissions/.

Each submission is validated first (gcrl_bench.submission); one invalid file stops the build with
every problem of every file. The numbers come from gcrl_bench.scoring, as in a report: per task
the mean final success over seeds with its Student-t interval, across tasks rliable's IQM, mean,
median and optimality gap with stratified-bootstrap intervals, ranked by IQM. Writes README.md
and plots/ (gcrl_bench.plots) and index.html (gcrl_bench.leaderboard_html), all deterministic:
the same submissions give the same files. Built-in agents without a submission are listed as
pending, never given numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcrl_bench import scoring
from gcrl_bench.submission import STUDY_SEEDS, read_submission, suite_tasks, validate

BUILD_REPS = 2000  # bootstrap resamples per interval
PLOTS = {"aggregates": "plots/aggregates.png", "profiles": "plots/profiles.png"}


class LeaderboardError(ValueError):
    """Submissions that cannot go on the leaderboard; the message lists every problem."""


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float  # nan: no interval
    high: float


@dataclass(frozen=True)
class Row:
    """One submission on the leaderboard."""

    rank: int
    name: str
    label: str
    agent: str
    authors: tuple[str, ...]
    link: str
    description: str
    seeds: int  # runs per task in the aggregates
    aggregates: dict[str, Estimate]  # scoring.METRICS -> estimate
    tasks: dict[str, Estimate]  # task -> mean final success over seeds and its interval
    isb: float  # mean over tasks of the per-task mean final ISB; nan without a Q function
    tsb: float


@dataclass(frozen=True)
class Board:
    tasks: tuple[str, ...]
    rows: tuple[Row, ...]  # ranked by IQM
    pending: tuple[str, ...]  # built-in agents with no submission yet
    reps: int
    seed: int


# -- reading ---------------------------------------------------------------------------------------
def load_submissions(folder: Path) -> list[dict]:
    """Every submission in `folder` (NAME.json), all valid; or a LeaderboardError with every
    problem of every file."""
    documents, problems = [], []
    for path in sorted(Path(folder).glob("*.json")):
        try:
            document = read_submission(path)
        except ValueError as error:
            problems.append(str(error))
            continue
        found = [str(p) for p in validate(document)]
        if isinstance(document, dict) and document.get("name") != path.stem:
            found.append(
                f"name: {document.get('name')!r}, but the file is {path.name}; name it NAME.json"
            )
        problems += [f"{path}: {p}" for p in found]
        documents.append(document)
    if problems:
        raise LeaderboardError(
            f"{len(problems)} problem(s) in {folder}; fix them (gcrl-bench leaderboard validate "
            "FILE) and build again:\n  " + "\n  ".join(problems)
        )
    return documents


def pending_builtins(documents: Sequence[dict]) -> tuple[str, ...]:
    """The built-in agents (gcrl-bench's entry points) that no submission was run with."""
    from gcrl_bench.agents import builtin_agents

    submitted = {d["agent"] for d in documents}
    return tuple(name for name in builtin_agents() if name not in submitted)


# -- the numbers -----------------------------------------------------------------------------------
def final_success(documents: Sequence[dict]) -> dict[tuple[str, str], dict[int, float]]:
    """{(task, submission name): {seed: final success}} on the suite's tasks."""
    tasks = set(suite_tasks())
    finals: dict[tuple[str, str], dict[int, float]] = {}
    for document in documents:
        for run in document["runs"]:
            if run["task"] in tasks:
                finals.setdefault((run["task"], document["name"]), {})[run["seed"]] = run[
                    "success_rate"
                ]
    return finals


def _bias(document: dict, task: str, key: str) -> float:
    return scoring.mean_or_nan([r[key] for r in document["runs"] if r["task"] == task])


def compute(
    documents: Sequence[dict], reps: int = BUILD_REPS, seed: int = scoring.BOOTSTRAP_SEED
) -> Board:
    """The ranked rows of the leaderboard; every document must be valid (load_submissions)."""
    tasks, pending = suite_tasks(), pending_builtins(documents)
    if not documents:
        return Board(tasks, (), pending, reps, seed)
    finals = final_success(documents)
    table = scoring.final_scores(finals)  # every valid submission has every suite task
    points, intervals = scoring.aggregate_intervals(table.scores, reps, seed)
    ranked = sorted(
        documents, key=lambda d: (-points[d["name"]][0], -points[d["name"]][1], d["name"])
    )
    rows = tuple(_row(rank, d, table, points, intervals) for rank, d in enumerate(ranked, 1))
    return Board(tasks, rows, pending, reps, seed)


def _row(
    rank: int, document: dict, table: scoring.ScoreTable, points: dict, intervals: dict
) -> Row:
    name = document["name"]
    aggregates = {
        metric: Estimate(
            float(points[name][m]), float(intervals[name][0, m]), float(intervals[name][1, m])
        )
        for m, metric in enumerate(scoring.METRICS)
    }
    per_task = {}
    for task in table.tasks:
        interval = scoring.seed_interval(
            [r["success_rate"] for r in document["runs"] if r["task"] == task]
        )
        per_task[task] = Estimate(interval.mean, interval.low, interval.high)
    return Row(
        rank=rank, name=name, label=document["label"], agent=document["agent"],
        authors=tuple(document["authors"]), link=document["link"],
        description=document["description"], seeds=len(table.seeds[name]),
        aggregates=aggregates, tasks=per_task,
        isb=scoring.mean_or_nan([_bias(document, t, "isb") for t in table.tasks]),
        tsb=scoring.mean_or_nan([_bias(document, t, "tsb") for t in table.tasks]),
    )  # fmt: skip


# -- the plots -------------------------------------------------------------------------------------
def draw_plots(documents: Sequence[dict], board: Board, folder: Path) -> list[Path]:
    """rliable's interval estimates and performance profiles of the ranked submissions."""
    from gcrl_bench import plots

    if not board.rows:
        return []
    table = scoring.final_scores(final_success(documents))
    order = [row.name for row in board.rows]
    colors = plots.agent_colors(order)
    points = {
        row.name: np.array([row.aggregates[m].value for m in scoring.METRICS]) for row in board.rows
    }
    intervals = {
        row.name: np.array([[row.aggregates[m].low for m in scoring.METRICS],
                            [row.aggregates[m].high for m in scoring.METRICS]])
        for row in board.rows
    }  # fmt: skip
    profiles, bands = scoring.performance_profiles(table.scores, board.reps, board.seed)
    return [
        plots.plot_aggregates(
            points, intervals, scoring.METRICS, order, colors, folder / PLOTS["aggregates"]
        ),
        plots.plot_profiles(scoring.TAUS, profiles, bands, colors, folder / PLOTS["profiles"]),
    ]


# -- Markdown --------------------------------------------------------------------------------------
def fmt(x: float, digits: int = 2) -> str:
    return "n/a" if math.isnan(x) else f"{x:.{digits}f}"


def fmt_estimate(e: Estimate) -> str:
    interval = "" if math.isnan(e.low) else f" [{e.low:.2f}, {e.high:.2f}]"
    return fmt(e.value) + interval


def _md_text(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


COLUMNS_NOTE = (
    "Final success is the test success rate of a run's last epoch at the paper budget (Table 1 of "
    "the study). IQM, mean, median and optimality gap (the mean shortfall from full success; lower "
    "is better) are rliable's aggregates over every run on the {tasks} suite tasks, with 95% "
    "stratified-bootstrap intervals ({reps} resamples, numpy seeded with {seed}). A task's column "
    "is the mean over seeds with its 95% Student-t interval. ISB and TSB are the shooting and "
    "shifting biases (defined in docs/metrics.md) of the last epoch's test episodes, averaged over "
    "seeds, then over tasks; n/a for agents without a Q function."
)


def markdown(board: Board) -> str:
    md = [
        "# gcrl-bench leaderboard",
        "",
        "Generated by `gcrl-bench leaderboard build` from the files in `submissions/`; do not edit "
        "by hand. The same table, sortable: [index.html](index.html). How to submit: "
        "[docs/writing-an-agent.md](../docs/writing-an-agent.md).",
        "",
        COLUMNS_NOTE.format(tasks=len(board.tasks), reps=board.reps, seed=board.seed),
        "",
    ]
    md += _ranking(board) + _details(board) + _pending(board)
    return "\n".join(md).rstrip() + "\n"


def _ranking(board: Board) -> list[str]:
    if not board.rows:
        return ["## Ranking", "", "No submissions yet.", ""]
    header = ["rank", "agent", *scoring.METRICS, "ISB", "TSB", *board.tasks, "seeds"]
    rows = [
        [str(r.rank), f"[{r.name}]({r.link})",
         *(fmt_estimate(r.aggregates[m]) for m in scoring.METRICS), fmt(r.isb), fmt(r.tsb),
         *(fmt_estimate(r.tasks[t]) for t in board.tasks), str(r.seeds)]
        for r in board.rows
    ]  # fmt: skip
    plots = [f"![{name}]({path})" for name, path in PLOTS.items()]
    return ["## Ranking", "", *_md_table(header, rows), "", *plots, ""]


def _details(board: Board) -> list[str]:
    if not board.rows:
        return []
    rows = [
        [
            r.name,
            f"`{r.label}`",
            f"`{r.agent}`",
            _md_text(", ".join(r.authors)),
            _md_text(r.description),
        ]
        for r in board.rows
    ]
    return [
        "## Submissions",
        "",
        *_md_table(["agent", "label", "--agent", "authors", "description"], rows),
        "",
    ]


def pending_note(board: Board) -> str:
    if not board.pending:
        return ""
    return (
        "The built-in agents' own paper-budget results do not exist yet for: "
        f"{', '.join(board.pending)}. "
        "Each appears in the table once its submission (`gcrl-bench run --agent NAME --task suite "
        f"--budget paper --seeds {len(STUDY_SEEDS)}`, then `gcrl-bench submit`) is added; until "
        "then it has no numbers here."
    )


def _pending(board: Board) -> list[str]:
    return ["## Pending", "", pending_note(board), ""] if board.pending else []


# -- building --------------------------------------------------------------------------------------
def build(
    folder: Path, reps: int = BUILD_REPS, seed: int = scoring.BOOTSTRAP_SEED, draw: bool = True
) -> list[Path]:
    """Writes folder/README.md and folder/index.html, and folder/plots/ when there are
    submissions and `draw`; returns the paths written."""
    from gcrl_bench.leaderboard_html import page
    from gcrl_bench.records import write_atomic

    folder = Path(folder)
    documents = load_submissions(folder / "submissions")
    board = compute(documents, reps, seed)
    written = []
    for name, text in (("README.md", markdown(board)), ("index.html", page(board))):
        write_atomic(folder / name, text.encode())
        written.append(folder / name)
    if not board.rows:
        for path in PLOTS.values():
            (folder / path).unlink(missing_ok=True)  # no submission: no stale plot
    elif draw:
        written += draw_plots(documents, board, folder)
    return written
