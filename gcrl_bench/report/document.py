"""`gcrl-bench report`: the Markdown report and its plots from a results folder.

Reads the run records (run.records), hands numbers to report.scoring and the results to
report.plots, and writes RESULTS/report.md with its PNGs under RESULTS/plots/.
Finished runs are scored; unfinished ones are listed and never scored; a finished run with a
corrupt record is listed with its problem (the file and field) and left out of every score.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcrl_bench.envs import TASKS
from gcrl_bench.report import plots, scoring
from gcrl_bench.report.plots import base_name
from gcrl_bench.report.tables import fmt, fmt_estimate, fmt_interval, md_table, md_text, ranked
from gcrl_bench.run.budgets import BUDGETS
from gcrl_bench.run.records import (
    RecordError,
    RunFolder,
    check_format,
    describe_cpu,
    run_folders,
    write_atomic,
)
from gcrl_bench.run.tracks import TRACKS, Track

REPORT_REPS = 2000  # bootstrap resamples per interval: a suite's report takes seconds


# -- loading --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Setup:
    """What fixes a run's numbers besides its config and seed, as its config.json recorded it."""

    code: str = "not recorded"
    libraries: str = "not recorded"
    torch_threads: str = "not recorded"
    cpu: str = "not recorded"
    resumed_from: str = "none"  # the epochs after which a resume changed the setup


@dataclass
class Run:
    task: str
    agent: str  # the run's label (gcrl_bench.run.specs.RunSpec.label), plus @budget when mixed
    seed: int
    budget: str  # the budget's name, plus the fields a --set changed
    final: dict
    epochs: list[dict]
    setup: Setup = Setup()


@dataclass
class Unfinished:
    task: str
    agent: str
    seed: int
    note: str  # how far it got
    error: str | None = None  # why its last attempt failed, if it did


@dataclass
class BadRun:
    task: str
    agent: str
    seed: int
    problem: str  # the RecordError: which file, which field


@dataclass
class Results:
    root: Path
    runs: list[Run]
    unfinished: list[Unfinished]
    bad: list[BadRun] = dataclasses.field(default_factory=list)


def _describe_budget(budget: dict) -> str:
    name = budget.get("name", "?")
    known = BUDGETS.get(name)
    registered = dataclasses.asdict(known) if known else {}
    changed = [
        f"{k}={v}" for k, v in sorted(budget.items()) if k != "name" and registered.get(k, v) != v
    ]
    return ",".join([name, *changed])


def load_results(root: Path) -> Results:
    """Every run under `root`: finished runs with their records, the unfinished ones, and the
    finished ones whose records are corrupt."""
    root = Path(root)
    has_marker = check_format(root, "report it with the gcrl-bench version that wrote it")
    folders = run_folders(root)
    if not has_marker and not folders:  # such as another tool's runs/
        raise RecordError(
            f"{root} is not a results folder (no gcrl-bench.json, and no runs/TASK/AGENT/seedN); "
            "give the --out folder of a gcrl-bench run"
        )
    runs, unfinished, bad = [], [], []
    for task, label, seed in folders:
        folder = RunFolder(root, task, label, seed)
        if not folder.is_finished():
            unfinished.append(Unfinished(task, label, seed, _progress(folder), folder.read_error()))
            continue
        try:
            runs.append(_load_run(folder, task, label, seed))
        except RecordError as error:  # one bad run must not hide the others
            bad.append(BadRun(task, label, seed, str(error)))
    if len({run.budget for run in runs}) > 1:  # agents are compared within one budget only
        for run in runs:
            run.agent = f"{run.agent}@{run.budget}"
    return Results(root, runs, unfinished, bad)


def _load_run(folder: RunFolder, task: str, label: str, seed: int) -> Run:
    names = [spec.name for spec in TASKS]
    if task not in names:  # a renamed folder, or another version's task
        raise RecordError(
            f"{folder.path}: {task!r} is no task of this gcrl-bench (its tasks: "
            f"{', '.join(names)}); report it with the version that made it, or delete it"
        )
    config = folder.read_json_config()
    budget = config["budget"]
    if not (isinstance(budget, dict) and isinstance(budget.get("name"), str)):
        raise RecordError(f"{folder.config}: budget {budget!r} is not a named budget's fields")
    final = folder.read_final()  # checks epochs.json against it, and their numbers
    epochs = folder.read_epochs()
    budget_text = _describe_budget(config["budget"])
    return Run(task, label, seed, budget_text, final, epochs, _setup(config))


def _setup(config: dict) -> Setup:
    versions, code, cpu = config.get("versions"), config.get("code"), config.get("cpu")
    threads = config.get("torch_threads")
    setup = Setup()
    if isinstance(versions, dict) and versions:
        own = str(versions.get("gcrl-bench", "?"))
        libraries = ", ".join(f"{k} {v}" for k, v in sorted(versions.items()) if k != "gcrl-bench")
        setup = dataclasses.replace(setup, code=f"gcrl-bench {own}", libraries=libraries)
    if isinstance(code, dict) and isinstance(code.get("commit"), str):
        changes = " with changes" if code.get("modified") else ""
        setup = dataclasses.replace(setup, code=f"{setup.code} at {code['commit'][:12]}{changes}")
    plugin = config.get("agent_code")
    if isinstance(plugin, dict) and isinstance(plugin.get("agent"), str):
        sha256 = plugin.get("sha256")
        source = f"SHA-256 {sha256[:12]}" if isinstance(sha256, str) else "no source file"
        setup = dataclasses.replace(setup, code=f"{setup.code}; agent {plugin['agent']} ({source})")
    if isinstance(threads, int):
        setup = dataclasses.replace(setup, torch_threads=str(threads))
    if isinstance(cpu, dict) and {"model", "kernels"} <= cpu.keys():
        setup = dataclasses.replace(setup, cpu=describe_cpu(cpu))
    earlier = config.get("earlier_setups")
    if isinstance(earlier, list) and earlier:
        epochs = ", ".join(str(e.get("epochs")) for e in earlier if isinstance(e, dict))
        setup = dataclasses.replace(setup, resumed_from=f"after epoch {epochs}")
    return setup


def _progress(folder: RunFolder) -> str:
    try:
        done = len(folder.read_epochs())
    except RecordError as error:
        return f"epochs.json unreadable ({error})"
    try:
        planned = folder.read_json_config()["budget"]["epochs"]
    except (RecordError, KeyError, TypeError):
        planned = "?"
    return f"{done} of {planned} epochs"


# -- the numbers ----------------------------------------------------------------------------------
def _bias(run: Run, key: str) -> float | None:
    return (run.final.get("bias") or {}).get(key)


SCORE_NAMES = {"final": "final success", "auc": "mean success over the epochs"}


@dataclass(frozen=True)
class Scoring:
    """How a results folder is scored: as the track its runs' budget is (None: no track's)."""

    track: Track | None
    score: str  # "final" or "auc" (gcrl_bench.run.tracks.SCORES): what the report ranks by
    why: str  # the sentence that says so

    @property
    def name(self) -> str:
        return SCORE_NAMES[self.score]

    @property
    def other(self) -> str:
        return "final" if self.score == "auc" else "auc"


def folder_scoring(runs: Sequence[Run]) -> Scoring:
    """The track whose budget (epochs included) every run was made with, and its score; final
    success, the paper track's score, where the runs are of no one track's budget."""
    budgets = sorted({run.budget for run in runs})
    track = next(
        (t for t in TRACKS.values() if [_describe_budget(t.budget_record())] == budgets), None
    )
    if track is not None:
        return Scoring(
            track,
            track.score,
            f"The runs' budget, {budgets[0]}, is track {track.name}'s (`gcrl-bench leaderboard "
            f"tracks`), so this report ranks by its score, {SCORE_NAMES[track.score]}, as the "
            f"board does, and shows {SCORE_NAMES['final' if track.score == 'auc' else 'auc']} "
            "beside it.",
        )
    what = f"budget {budgets[0]} is" if len(budgets) == 1 else "runs of several budgets are"
    return Scoring(
        None,
        "final",
        f"The {what} no track's, so this report ranks by final success (the paper track's "
        "score) and shows mean success over the epochs beside it.",
    )


def run_score(run: Run, score: str) -> float:
    """A run's final success, or its mean success over its epochs (the area under its curve)."""
    if score == "final":
        return run.final["success_rate"]
    return float(np.mean([epoch["success_rate"] for epoch in run.epochs]))


def task_rows(runs: Sequence[Run]) -> list[dict]:
    """One row per (task, agent): both scores' mean and CI over seeds, bias means, counts."""
    rows = []
    for task, agent in sorted({(r.task, r.agent) for r in runs}):
        group = sorted(
            (r for r in runs if (r.task, r.agent) == (task, agent)), key=lambda r: r.seed
        )
        row = {
            "task": task,
            "agent": agent,
            "seeds": [r.seed for r in group],
            "final": scoring.seed_interval([run_score(r, "final") for r in group]),
            "auc": scoring.seed_interval([run_score(r, "auc") for r in group]),
            "epochs": sorted({r.final["epochs"] for r in group}),
            "env_steps": scoring.mean_or_nan([r.final["env_steps"] for r in group]),
            "minutes": scoring.mean_or_nan([r.final["wall_time"] / 60 for r in group]),
        }
        for key in ("isb", "isb_abs", "tsb", "tsb_abs"):
            row[key] = scoring.mean_or_nan([_bias(r, key) for r in group])
        rows.append(row)
    return rows


def run_scores(runs: Sequence[Run], score: str) -> dict[tuple[str, str], dict[int, float]]:
    """{(task, agent): {seed: the run's score}}, what scoring.final_scores takes."""
    scores: dict[tuple[str, str], dict[int, float]] = {}
    for run in runs:
        scores.setdefault((run.task, run.agent), {})[run.seed] = run_score(run, score)
    return scores


def final_success(runs: Sequence[Run]) -> dict[tuple[str, str], dict[int, float]]:
    """{(task, agent): {seed: final success}}."""
    return run_scores(runs, "final")


# -- the reference of the comparisons --------------------------------------------------------------
DEFAULT_REFERENCES = ("br-mher", "her")  # the study's method, else the base all others extend


@dataclass(frozen=True)
class Reference:
    """The agent the others are compared with: one of the folder's, or the board's runs of a
    built-in on the folder's track (then `scores` holds them)."""

    label: str
    scores: dict[tuple[str, str], dict[int, float]] | None = None  # the board's, by task

    @property
    def from_board(self) -> bool:
        return self.scores is not None


# The board's runs of a built-in on a track, as a Reference, or a str saying why there are none;
# the leaderboard wing provides it (gcrl_bench.board.leaderboard.reference_runs).
BoardRuns = Callable[[str, "Track | None"], "Reference | str"]


def _no_board(name: str, track: Track | None) -> str:
    return "no leaderboard was given to compare with"


def _base(label: str) -> str:
    return base_name(label)


def pick_reference(
    agents: Sequence[str], wanted: str | None, scored: Scoring, board: BoardRuns = _no_board
) -> Reference | str:
    """The reference agent: `wanted` (a label, or an agent name such as br-mher), else BR-MHER,
    else HER, else the first by name; where the folder has no other agent to
    compare with, the board's runs of it on the folder's track. A str says why there is none;
    a ValueError that `wanted` names no agent here or on the board."""
    if wanted is not None:
        exact = [a for a in agents if a == wanted] or [a for a in agents if _base(a) == wanted]
        if len(exact) > 1:
            raise ValueError(
                f"--reference {wanted} names {len(exact)} agents here ({', '.join(exact)}); give "
                "one of these labels"
            )
        if exact:
            return Reference(exact[0])
        found = board(wanted, scored.track)
        if isinstance(found, Reference):
            return found
        raise ValueError(
            f"--reference {wanted}: no such agent in this results folder (its agents: "
            f"{', '.join(agents)}), and {found}; give one of its agents"
        )
    for name in DEFAULT_REFERENCES:
        present = sorted(a for a in agents if _base(a) == name)
        if present and len(agents) > 1:
            return Reference(present[0])
    if len(agents) > 1:  # the first by name
        return Reference(sorted(agents)[0])
    found = board("br-mher", scored.track)
    if isinstance(found, Reference):
        return found
    return (
        f"{agents[0]} is the only agent here, and {found}. Run a reference agent on the same "
        "tasks, budget and seeds into this folder (`gcrl-bench run --agent br-mher ...`), or "
        "name one with --reference."
    )


def _epoch_values(group: Sequence[Run], length: int, get) -> np.ndarray:
    """get(epoch record) for the first `length` epochs of each run: [runs, epochs], nan if None."""
    values = [[get(e) for e in run.epochs[:length]] for run in group]
    return np.array([[math.nan if v is None else v for v in row] for row in values], float)


CURVES = {"success rate (test)": "success_rate", "ISB (mean)": "isb", "TSB (mean)": "tsb"}


def task_curves(runs: Sequence[Run], task: str) -> dict[str, dict[str, tuple]]:
    """{panel title: {agent: (x, mean, low, high)}} for a task's success, ISB and TSB curves;
    x is the env steps, the others scoring.curve_band of the seeds ([epochs] each)."""
    panels: dict[str, dict[str, tuple]] = {title: {} for title in CURVES}
    for agent in sorted({r.agent for r in runs if r.task == task}):
        group = [r for r in runs if (r.task, r.agent) == (task, agent)]
        length = min(len(r.epochs) for r in group)  # the epochs every seed has
        if length == 0:
            continue
        x = np.nanmean(_epoch_values(group, length, lambda e: e["env_steps"]), axis=0)  # [epochs]
        for title, key in CURVES.items():
            if key == "success_rate":
                curves = _epoch_values(group, length, lambda e: e["success_rate"])
            else:
                curves = _epoch_values(group, length, lambda e, k=key: (e.get("bias") or {}).get(k))
            if not np.isnan(curves).all():  # an agent without a Q function reports no bias
                panels[title][agent] = (x, *scoring.curve_band(curves))
    if not any(panels[title] for title in list(CURVES)[1:]):
        return {"success rate (test)": panels["success rate (test)"]}
    return panels


# -- Markdown -------------------------------------------------------------------------------------
def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text)


class _Figures:
    """Draws the report's PNGs under RESULTS/plots/ and gives their Markdown links; with
    draw=False it draws and links nothing (the tests' fast path)."""

    def __init__(self, folder: Path, draw: bool):
        self.folder, self.draw = folder, draw

    def __call__(self, name: str, alt: str, plot, *args, **kwargs) -> list[str]:
        if not self.draw:
            return []
        plot(*args, self.folder / name, **kwargs)
        return [f"![{alt}](plots/{name})", ""]


def _header(results: Results, scored: Scoring) -> list[str]:
    runs = results.runs
    budgets = sorted({r.budget for r in runs})
    failed = sum(bool(u.error) for u in results.unfinished)
    md = [
        "# gcrl-bench report",
        "",
        f"Results folder `{results.root}`: {_count(len(runs), 'finished run')} "
        f"({_count(len({r.agent for r in runs}), 'agent')} x "
        f"{_count(len({r.task for r in runs}), 'task')}), "
        f"{len(results.unfinished)} unfinished"
        + (f" ({failed} failed)" if failed else "")
        + (f", {len(results.bad)} with bad records" if results.bad else "")
        + f"; budget {', '.join(budgets) or 'n/a'}"
        + (" (each agent label carries its budget)" if len(budgets) > 1 else "")
        + ".",
        "",
        "Two scores per run, from the success rate of its deterministic test episodes after each "
        "epoch (success at an episode's last step): **final success**, the last epoch's, and "
        "**mean success over the epochs** (the area under the success curve: how soon an agent "
        "learns, where final success saturates). ISB and TSB are the shooting and shifting "
        "biases (gcrl-bench defines them in docs/metrics.md) of the last epoch's test episodes; "
        '"n/a" where an agent has no Q function.',
        "",
    ]
    if not runs:
        return md + ["No finished runs yet.", ""]
    return md + [f"**Ranked by {scored.name}.** {scored.why}", ""]


def _task_section(rows: list[dict], scored: Scoring) -> list[str]:
    if not rows:
        return []
    t_values = ", ".join(
        f"t = {scoring.stats.t.ppf(0.975, n - 1):.2f} for {n} seeds"
        for n in sorted({len(r["seeds"]) for r in rows})
        if n > 1
    )
    md = [
        "## Scores per task",
        "",
        "Mean over seeds and its 95% confidence interval: Student t, mean ± t·s/√n with s the "
        f"standard deviation over the n seeds ({t_values or 'one seed: no interval'}), clipped to "
        "[0, 1]. Few seeds give wide intervals; one seed gives none (n/a). ISB and TSB: the mean "
        "over seeds of each run's final-epoch mean, and of its mean absolute value (|ISB|, |TSB|).",
        "",
    ]
    names = {"final": "final success", "auc": "mean success over epochs"}
    order = [scored.score, scored.other]
    header = ["task", "agent", "seeds", *(f"{names[k]} [95% CI]" for k in order)]
    header[3] = f"**{header[3]}** (ranks)"

    def cell(x: scoring.Interval) -> str:
        return fmt_estimate(x.mean, x.low, x.high) + (" [n/a]" if math.isnan(x.low) else "")

    md += md_table(
        [*header, "ISB", "\\|ISB\\|", "TSB", "\\|TSB\\|", "epochs", "env steps", "min/run"],
        [
            [r["task"], r["agent"], str(len(r["seeds"]))]
            + [cell(r[k]) for k in order]
            + [fmt(r[k]) for k in ("isb", "isb_abs", "tsb", "tsb_abs")]
            + ["/".join(map(str, r["epochs"])), f"{r['env_steps']:.0f}", fmt(r["minutes"], 1)]
            for r in rows
        ],
        [False, False] + [True] * 10,
    )
    return md + [""]


def _estimate(points: np.ndarray, intervals: np.ndarray, m: int, interval: bool) -> str:
    if not interval:
        return fmt(points[m]) + " [n/a]"
    return fmt_estimate(points[m], *intervals[:, m])


def _aggregate_sections(
    runs: Sequence[Run],
    scored: Scoring,
    reference: str | None,
    board: BoardRuns,
    figure: _Figures,
    styles: dict,
    reps: int,
    seed: int,
) -> list[str]:
    table = scoring.final_scores(run_scores(runs, scored.score))
    md = ["## Aggregates across tasks", ""]
    if not table.scores:
        return md + ["None: no task has a finished run of every agent.", ""] + _left_out(table)
    points, intervals = scoring.aggregate_intervals(table.scores, reps, seed)
    other = scoring.final_scores(run_scores(runs, scored.other))
    other_points, other_intervals = scoring.aggregate_intervals(other.scores, reps, seed)
    order = ranked(list(table.scores), points)
    md += [
        f"rliable over the {scored.name} of every run on the {len(table.tasks)} task(s) every "
        f"agent has: {', '.join(table.tasks)}. Ranked by IQM, ties by mean; the optimality gap is "
        f"the mean shortfall from a score of 1 (lower is better). The last column is the IQM of "
        f"the other score, {SCORE_NAMES[scored.other]}. 95% stratified-bootstrap intervals "
        f"(percentile, {reps} resamples of the seeds within each task; numpy seeded with {seed}, "
        "so the same records give the same intervals)."
        + _few_seeds_note(min(len(seeds) for seeds in table.seeds.values())),
        "",
    ]
    md += md_table(
        ["rank", "agent", "runs", *scoring.METRICS, f"IQM of {SCORE_NAMES[scored.other]}"],
        [
            [str(i + 1), a, f"{len(table.seeds[a])}x{len(table.tasks)}"]
            + [_estimate(points[a], intervals[a], m, len(table.seeds[a]) > 1) for m in range(4)]
            + [_estimate(other_points[a], other_intervals[a], 0, len(table.seeds[a]) > 1)]
            for i, a in enumerate(order)
        ],
        [True, False] + [True] * 6,
    )
    md += [""] + _left_out(table)
    md += figure(
        "aggregates.png",
        "aggregates",
        plots.plot_aggregates,
        points,
        intervals,
        scoring.METRICS,
        order,
        styles,
        xlabel=scored.name,
    )
    md += _improvement_section(runs, table, scored, reference, board, figure, styles, reps, seed)
    profiles, bands = scoring.performance_profiles(table.scores, reps, seed)
    md += [
        "## Performance profiles",
        "",
        f"The fraction of runs (every seed on every task above) whose {scored.name} exceeds τ, "
        "with 95% stratified-bootstrap bands.",
        "",
    ]
    return md + figure(
        "profiles.png",
        "performance profiles",
        plots.plot_profiles,
        scoring.TAUS,
        profiles,
        bands,
        styles,
        xlabel=scored.name,
        order=order,
    )


def _improvement_section(
    runs: Sequence[Run],
    table: scoring.ScoreTable,
    scored: Scoring,
    wanted: str | None,
    board: BoardRuns,
    figure: _Figures,
    styles: dict,
    reps: int,
    seed: int,
) -> list[str]:
    reference = pick_reference(list(table.scores), wanted, scored, board)
    if isinstance(reference, str):
        return ["## Probability of improvement", "", f"None: {reference}", ""]
    scores = table.scores
    where = "this folder's runs"
    if reference.from_board:
        own = run_scores([r for r in runs if r.agent in table.scores], scored.score)
        board = {k: v for k, v in reference.scores.items() if k[0] in table.tasks}
        merged = scoring.final_scores({**own, **board})
        if reference.label not in merged.scores:
            return [
                "## Probability of improvement",
                "",
                f"None: the board's {reference.label} has no runs on {', '.join(table.tasks)}.",
                "",
            ]
        scores = merged.scores
        seeds = ", ".join(map(str, merged.seeds[reference.label]))
        where = f"the board's runs of track {scored.track.name} (seeds {seeds})"
    pairs = [(x, reference.label) for x in scores if x != reference.label]
    md = [f"## Probability of improvement over {reference.label}", ""]
    p_points, p_intervals = scoring.improvement_intervals(scores, pairs, reps, seed)
    md += [
        f"P(X > {reference.label}), the reference agent ({where}; `--reference AGENT` names "
        f"another): the probability that a run of X on a task has a higher {scored.name} than a "
        "run of the reference on it, averaged over the tasks above; ties count half. 95% "
        "stratified independent-bootstrap intervals. Above 0.5 favours X.",
        "",
    ]
    md += md_table(
        ["X", "Y", "P(X > Y)", "95% CI"],
        [[x, y, fmt(p_points[(x, y)]), fmt_interval(*p_intervals[(x, y)])] for x, y in pairs],
        [False, False, True, True],
    )
    return (
        md
        + [""]
        + figure(
            "improvement.png",
            "probability of improvement",
            plots.plot_improvement,
            p_points,
            p_intervals,
            styles,
        )
    )


def _few_seeds_note(fewest: int) -> str:
    if fewest < 2:
        return " One seed gives no interval (n/a)."
    if fewest >= 5:
        return ""
    return (
        f" With as few as {fewest} seeds per task these intervals are too narrow: a bootstrap "
        "only resamples the scores it has, so read them next to the per-task t intervals."
    )


def _left_out(table: scoring.ScoreTable) -> list[str]:
    if not table.left_out:
        return []
    return (
        ["Left out of the aggregates, so that every agent is scored on the same tasks:", ""]
        + [f"- {note}" for note in table.left_out]
        + [""]
    )


def _curve_section(runs: list[Run], figure: _Figures, styles: dict) -> list[str]:
    tasks = sorted({r.task for r in runs})
    if not tasks or not figure.draw:
        return []
    md = [
        "## Curves per task",
        "",
        "Test success rate and the mean ISB and TSB of the test episodes after each epoch, against "
        "training env steps: the mean over seeds, with a band from the lowest to the highest seed.",
        "",
    ]
    for task in tasks:
        md += [f"### {task}", ""] + figure(
            f"curves_{_slug(task)}.png",
            f"{task} curves",
            plots.plot_task_curves,
            task,
            task_curves(runs, task),
            styles,
        )
    return md


def _setup_section(runs: list[Run]) -> list[str]:
    if not runs:
        return []
    counts = Counter(run.setup for run in runs)
    shared = "one setup" if len(counts) == 1 else f"{len(counts)} setups"
    md = [
        "## How the runs were made",
        "",
        "A seed fixes a run's numbers for given code, library versions, torch thread count and "
        "CPU: rerun with the same and they come back to the bit; elsewhere they drift apart "
        f"from the last bits on. The finished runs have {shared}, as their config.json "
        "recorded them (the setup of their last start; a run resumed on another setup than its "
        "earlier attempts' says after which epochs).",
        "",
    ]
    md += md_table(
        ["runs", "code", "libraries", "torch threads", "CPU", "setup changed"],
        [
            [str(n), md_text(s.code), md_text(s.libraries), s.torch_threads, md_text(s.cpu)]
            + [s.resumed_from]
            for s, n in counts.most_common()
        ],
        [True, False, False, True, False, False],
    )
    return md + [""]


def _unfinished_section(unfinished: list[Unfinished]) -> list[str]:
    md = ["## Unfinished runs", ""]
    if not unfinished:
        return md + ["None.", ""]
    failed = [u for u in unfinished if u.error]
    md += [
        "Not scored anywhere above; rerun the same `gcrl-bench run` command to finish them"
        + ("; a failed run fails again until what its error names is fixed." if failed else "."),
        "",
    ]
    md += md_table(
        ["task", "agent", "seed", "progress"],
        [
            [u.task, u.agent, str(u.seed), u.note + (f"; failed: {u.error}" if u.error else "")]
            for u in unfinished
        ],
        [False, False, True, False],
    )
    return md + [""]


def _bad_section(bad: list[BadRun]) -> list[str]:
    if not bad:
        return []
    md = [
        "## Runs with bad records",
        "",
        "Finished runs whose records are corrupt or disagree with each other, left out of every "
        "score above; delete a run's folder and rerun the same `gcrl-bench run` command to "
        "recompute it.",
        "",
    ]
    md += md_table(
        ["task", "agent", "seed", "problem"],
        [[b.task, b.agent, str(b.seed), b.problem.replace("|", "\\|")] for b in bad],
        [False, False, True, False],
    )
    return md + [""]


def write_report(
    root: Path,
    reps: int = REPORT_REPS,
    seed: int = scoring.BOOTSTRAP_SEED,
    draw: bool = True,
    reference: str | None = None,
    board: BoardRuns = _no_board,
) -> Path:
    """Writes RESULTS/report.md (and, with `draw`, its PNGs under RESULTS/plots/); returns the
    report's path. `reps` bootstrap resamples per interval, drawn from `seed`; `reference` the
    agent the comparisons are with (pick_reference's default where None); `board` finds the
    board's runs of an agent, for a folder with no other agent to compare with."""
    return render_report(load_results(Path(root)), reps, seed, draw, reference, board)


def render_report(
    results: Results,
    reps: int = REPORT_REPS,
    seed: int = scoring.BOOTSTRAP_SEED,
    draw: bool = True,
    reference: str | None = None,
    board: BoardRuns = _no_board,
) -> Path:
    """write_report of records already loaded with load_results."""
    runs = results.runs
    figure = _Figures(results.root / "plots", draw)
    styles = plots.agent_styles(sorted({r.agent for r in runs}))
    scored = folder_scoring(runs)
    md = _header(results, scored) + _task_section(task_rows(runs), scored)
    if runs:
        md += _aggregate_sections(runs, scored, reference, board, figure, styles, reps, seed)
    md += _curve_section(runs, figure, styles) + _setup_section(runs)
    md += _unfinished_section(results.unfinished)
    md += _bad_section(results.bad)
    path = results.root / "report.md"
    write_atomic(path, "\n".join(md).encode())
    return path
