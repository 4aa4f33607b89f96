"""The study's results claims, each against the committed records: docs/claims.md.

    python benchmarks/claims.py            # write docs/claims.md from the records
    python benchmarks/claims.py --check    # exit 1, naming the parts, if docs/claims.md is stale

The claims are data, in benchmarks/study_claims.py. The records are the leaderboard's submission
files (leaderboard/submissions/<track>/*.json) and the lite track's results folder
(benchmarks/results/lite); only records of today's goal statistics count (their code is commit
5e35ac0 or later, unmodified). Every number and verdict on the page is computed here: scores per
run, Welch t intervals of each comparison, verdicts, and the planner's cost of what is missing.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import subprocess
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from scipy import stats
from study_claims import (
    AGENTS,
    CLAIMS,
    MARGIN,
    ONE_STEP,
    STUDY_EPOCHS,
    STUDY_SEEDS,
    SUITE,
    Claim,
    Comparison,
    Score,
    Term,
    agent_and_steps,
    group_order,
)

from gcrl_bench.board.submission import SubmissionError, read_submission
from gcrl_bench.envs import UnknownNameError
from gcrl_bench.report.tables import fmt, md_table
from gcrl_bench.run.budgets import get_budget
from gcrl_bench.run.records import RecordError, RunFolder, run_folders

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "claims.md"
SUBMISSIONS = ROOT / "leaderboard" / "submissions"
RESULTS = (ROOT / "benchmarks" / "results" / "lite",)
STALE = ROOT / "benchmarks" / "results" / "stale"
COMMAND = "python benchmarks/claims.py"

BOUNDARY = "5e35ac0"  # the goal statistics the suite takes now; records made before are stale
CONFIDENCE = 0.95

# -- scores: one number per run --------------------------------------------------------------------
SCORES: dict[str, str] = {
    "final": "final success, the test success rate of the run's last epoch",
    "auc": "mean success, the test success rate averaged over the run's epochs (learning "
    "efficiency; the quick and lite tracks' score)",
    "isb_abs": "the mean absolute shooting bias of the last epoch's test episodes",
    "tsb_abs": "the mean absolute shifting bias of the last epoch's test episodes",
    "fall": "the test success rate's fall below its best epoch so far, averaged over the "
    "epochs: 0 for a curve that never falls (the stability of a trajectory)",
}
SHORT = {"final": "final", "auc": "mean", "isb_abs": "|ISB|", "tsb_abs": "|TSB|", "fall": "fall"}


# -- evidence: the runs of the committed records ---------------------------------------------------
@dataclass(frozen=True)
class Epoch:
    success: float
    isb_abs: float | None
    tsb_abs: float | None


@dataclass(frozen=True)
class Run:
    """One finished run of a record, as the claims read it."""

    source: str  # where its record is: a submission file or a results folder
    task: str
    label: str
    seed: int
    budget: str  # "paper" for the study's protocol (any number of epochs), else the budget's name
    commit: str
    epochs: tuple[Epoch, ...]

    def cut(self, epochs: int) -> Run:
        """The run as its first `epochs` epochs made it (a budget never changes the algorithm,
        so a run of more epochs holds a shorter run's records as they are)."""
        return dataclasses.replace(self, epochs=self.epochs[:epochs])


@dataclass(frozen=True)
class Evidence:
    runs: tuple[Run, ...]
    sources: tuple[str, ...]  # one line per source: what it holds
    excluded: tuple[str, ...]  # one line per record read and not counted, with why
    stale: tuple[tuple[str, str, int], ...]  # (task, label, seed) of benchmarks/results/stale


def shown(path: Path) -> str:
    """A path as the page names it: from the repository root where it lies inside it."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def epoch_of(record: dict) -> Epoch:
    bias = record.get("bias") or {}
    return Epoch(float(record["success_rate"]), bias.get("isb_abs"), bias.get("tsb_abs"))


def budget_of(budget: dict) -> str:
    """ "paper" where a recorded budget is the study's protocol but for its epochs, else its name
    (a budget whose fields differ from its name's is named with "changed")."""
    paper = dataclasses.asdict(get_budget("paper"))
    same = {k: v for k, v in budget.items() if k not in ("name", "epochs")}
    if same == {k: v for k, v in paper.items() if k not in ("name", "epochs")}:
        return "paper"
    name = str(budget.get("name"))
    try:
        preset = dataclasses.asdict(get_budget(name))
    except UnknownNameError:  # a budget of another gcrl-bench
        return f"{name} (changed)"
    return name if budget == preset else f"{name} (changed)"


@functools.cache
def descends_from_boundary(commit: str) -> bool | None:
    """Whether `commit` is BOUNDARY or made after it, by this checkout's git history; None where
    the history lacks the commit."""
    found = subprocess.run(
        ["git", "-C", str(ROOT), "merge-base", "--is-ancestor", BOUNDARY, commit],
        capture_output=True,
    )
    return {0: True, 1: False}.get(found.returncode)


def check_history() -> None:
    found = subprocess.run(
        ["git", "-C", str(ROOT), "cat-file", "-e", f"{BOUNDARY}^{{commit}}"], capture_output=True
    )
    if found.returncode != 0:
        raise SystemExit(
            f"{COMMAND}: this checkout's git history lacks commit {BOUNDARY}, which tells current "
            "records from stale ones; run it in a full clone (git fetch --unshallow)"
        )


def why_not_counted(code: dict | None, execution: dict) -> str | None:
    """Why a record is no evidence, or None where it counts: made by today's code (a commit at
    or after BOUNDARY, unmodified) with the study's serial fp32 loop."""
    if not isinstance(code, dict) or not isinstance(code.get("commit"), str):
        return "names no code commit, so it may predate the current goal statistics"
    commit = code["commit"][:7]
    if code.get("modified") is not False:
        return f"made from modified or unknown code at {commit}"
    current = descends_from_boundary(code["commit"])
    if current is None:
        return f"its commit {commit} is not in this checkout's history"
    if not current:
        return f"made at {commit}, before {BOUNDARY} changed the goal statistics (stale)"
    loop = [key for key in ("overlap", "compile") if execution.get(key)]
    if execution.get("precision", "fp32") != "fp32":
        loop.append(f"precision {execution['precision']}")
    if loop:
        return f"made with {', '.join(loop)}, not the study's serial fp32 loop"
    return None


def submission_runs(path: Path) -> tuple[list[Run], list[str]]:
    """The runs of one submission file that count, and the ones that do not, with why."""
    document = read_submission(path)
    runs, excluded = [], []
    for entry in document["runs"]:
        where = f"{shown(path)}: {entry['task']} seed {entry['seed']}"
        if why := why_not_counted(entry.get("code"), entry):
            excluded.append(f"{where} ({why})")
            continue
        epochs = tuple(epoch_of(e) for e in entry["epoch_records"])
        runs.append(
            Run(
                shown(path),
                entry["task"],
                document["label"],
                entry["seed"],
                budget_of(entry["budget"]),
                entry["code"]["commit"],
                epochs,
            )
        )
    return runs, excluded


def folder_runs(root: Path) -> tuple[list[Run], list[str]]:
    """The finished runs of one results folder that count, and the ones that do not, with why."""
    runs, excluded = [], []
    for task, label, seed in run_folders(root):
        folder = RunFolder(root, task, label, seed)
        where = f"{shown(root)}: {task}/{label}/seed{seed}"
        if not folder.is_finished():
            excluded.append(f"{where} (unfinished)")
            continue
        try:
            config = folder.read_json_config()
            folder.read_final()  # checks final.json against epochs.json
            records = folder.read_epochs()
        except RecordError as error:
            excluded.append(f"{where} (unreadable: {str(error).split(';')[0]})")
            continue
        if why := why_not_counted(config.get("code"), config):
            excluded.append(f"{where} ({why})")
            continue
        epochs = tuple(epoch_of(e) for e in records)
        runs.append(
            Run(
                shown(root),
                task,
                label,
                seed,
                budget_of(config["budget"]),
                config["code"]["commit"],
                epochs,
            )
        )
    return runs, excluded


def describe_source(name: str, runs: Sequence[Run], files: int | None = None) -> str:
    if not runs:
        return f"{name}: no run counted"
    tasks = sorted({r.task for r in runs}, key=lambda t: (t not in SUITE, t))
    budgets = sorted({r.budget for r in runs})
    epochs = sorted({len(r.epochs) for r in runs})
    commits = sorted({r.commit[:7] for r in runs})
    held = f"{files} files, " if files is not None else ""
    return (
        f"{name}: {held}{len(runs)} runs counted; {', '.join(tasks)}; budget "
        f"{', '.join(budgets)}, {', '.join(map(str, epochs))} epochs; code {', '.join(commits)}"
    )


def load_evidence(submissions: Path, results: Sequence[Path], stale: Path) -> Evidence:
    """Every run of the submission files under `submissions`/<track>/ and of the results
    folders `results`, counted or not; and the stale records' runs (by their folders)."""
    check_history()
    runs: list[Run] = []
    sources, excluded = [], []
    for track in sorted(p for p in submissions.glob("*") if p.is_dir()):
        files = sorted(track.glob("*.json"))
        found: list[Run] = []
        for path in files:
            try:
                counted, left = submission_runs(path)
            except SubmissionError as error:
                excluded.append(f"{shown(path)} (unreadable: {error})")
                continue
            found += counted
            excluded += left
        sources.append(describe_source(f"{shown(track)}/*.json", found, len(files)))
        runs += found
    for root in results:
        if not (root / "runs").is_dir():
            sources.append(f"{shown(root)}: absent, no runs")
            continue
        counted, left = folder_runs(root)
        sources.append(describe_source(shown(root), counted))
        runs += counted
        excluded += left
    stale_runs = tuple(run_folders(stale)) if stale.is_dir() else ()
    if stale_runs:
        sources.append(
            f"{shown(stale)}: {len(stale_runs)} runs made before {BOUNDARY}; stale, not evidence"
        )
    return Evidence(tuple(runs), tuple(sources), tuple(excluded), stale_runs)


# -- one run's score ------------------------------------------------------------------------------
def run_score(run: Run, score: Score) -> float | None:
    """The run's score (None where its agent has no such number, as WGCSL has no Q function)."""
    curve = np.array([e.success for e in run.epochs], float)  # [epochs]
    if score == "final":
        return float(curve[-1])
    if score == "auc":
        return float(curve.mean())
    if score == "fall":
        return float((np.maximum.accumulate(curve) - curve).mean())
    value = getattr(run.epochs[-1], score)
    return None if value is None else float(value)


# -- intervals and verdicts: pure functions over numbers ------------------------------------------
@dataclass(frozen=True)
class Estimate:
    value: float
    low: float  # nan: no interval (a group with fewer than two seeds)
    high: float


def welch_contrast(
    groups: Sequence[tuple[float, Sequence[float]]], confidence: float = CONFIDENCE
) -> Estimate:
    """sum_k w_k mean(x_k) over groups (w_k, x_k), with its Welch t interval.

    Each group's seeds are independent runs, so the contrast's variance is sum_k w_k^2 s_k^2 /
    n_k (s_k the sample standard deviation), with the Welch-Satterthwaite degrees of freedom;
    for two groups with weights +1 and -1 this is Welch's t interval of a difference of means,
    for one group with weight 1 Student's t interval of a mean.
    """
    value = sum(w * float(np.mean(x)) for w, x in groups)
    if any(len(x) < 2 for _, x in groups):
        return Estimate(value, math.nan, math.nan)
    parts = [w**2 * float(np.var(x, ddof=1)) / len(x) for w, x in groups]  # [groups]
    variance = sum(parts)
    if variance == 0.0:  # every seed of every group alike: no spread to widen the interval
        return Estimate(value, value, value)
    df = variance**2 / sum(p**2 / (len(x) - 1) for p, (_, x) in zip(parts, groups, strict=True))
    half = float(stats.t.ppf((1 + confidence) / 2, df)) * math.sqrt(variance)
    return Estimate(value, value - half, value + half)


Verdict = Literal["reproduced", "contradicted", "inconclusive", "not measured"]
VERDICTS: tuple[Verdict, ...] = ("reproduced", "contradicted", "inconclusive", "not measured")


def outcome(kind: str, estimate: Estimate, target: float = 0.0, margin: float = MARGIN) -> str:
    """Where the interval lies: above, below or across 0 (`greater`); inside, outside or across
    target +- margin (`near`); "no interval" without one."""
    if math.isnan(estimate.low):
        return "no interval"
    if kind == "greater":
        if estimate.low > 0:
            return "above 0"
        return "below 0" if estimate.high < 0 else "across 0"
    band = f"{fmt(target - margin)} to {fmt(target + margin)}"
    if target - margin <= estimate.low and estimate.high <= target + margin:
        return f"inside {band}"
    if estimate.high < target - margin or estimate.low > target + margin:
        return f"outside {band}"
    return f"across the edge of {band}"


def verdict_of(found: str) -> Verdict:
    """The verdict that an outcome of records at the study's full protocol gives."""
    if found.startswith(("above", "inside")):
        return "reproduced"
    if found.startswith(("below", "outside")):
        return "contradicted"
    return "inconclusive"


def claim_verdict(verdicts: Sequence[Verdict]) -> Verdict:
    """A claim's verdict from its comparisons': contradicted where any is (the claims say
    "consistently", "across all cases"), reproduced where all are, not measured where none is
    measured, else inconclusive."""
    if "contradicted" in verdicts:
        return "contradicted"
    if verdicts and all(v == "reproduced" for v in verdicts):
        return "reproduced"
    if all(v == "not measured" for v in verdicts):
        return "not measured"
    return "inconclusive"


# -- a comparison against the runs ----------------------------------------------------------------
Level = Literal["protocol", "partial", "other budget", "none"]


@dataclass(frozen=True)
class Result:
    comparison: Comparison
    level: Level
    epochs: int  # the epochs of the runs compared (each cut to as many)
    budget: str
    groups: tuple[tuple[Term, tuple[Run, ...]], ...]  # each term with the runs it averages
    estimate: Estimate | None
    found: str  # outcome(), or why there is none
    verdict: Verdict

    @property
    def reason(self) -> str:
        if self.level == "partial":
            return f"partial: {self.epochs} of {STUDY_EPOCHS} epochs"
        if self.level == "other budget":
            return f"other budget: {self.budget}"
        if self.level == "protocol" and self.found == "no interval":
            return "fewer than 2 seeds"
        return ""


def merged(terms: Sequence[Term]) -> tuple[Term, ...]:
    """The terms with one per (task, label), weights summed, zero weights dropped."""
    weights: dict[tuple[str, str], float] = {}
    for term in terms:
        key = (term.task, term.label)
        weights[key] = weights.get(key, 0.0) + term.weight
    return tuple(Term(w, *key) for key, w in weights.items() if abs(w) > 1e-12)


def one_per_seed(runs: Iterable[Run]) -> tuple[Run, ...]:
    """Of runs of one agent and task, one per study seed: the one of most epochs."""
    best: dict[int, Run] = {}
    for run in runs:
        held = best.get(run.seed)
        if run.seed in STUDY_SEEDS and (held is None or len(run.epochs) > len(held.epochs)):
            best[run.seed] = run
    return tuple(best[s] for s in sorted(best))


def choose_runs(
    terms: Sequence[Term], index: dict[tuple[str, str], list[Run]]
) -> tuple[Level, int, str, list[tuple[Run, ...]]]:
    """The runs each term averages, at the best level every term has: the study's protocol
    (each run cut to the fewest epochs every term reaches, at most 50: partial below 50), else
    one other budget that every term has, else none."""
    found = [index.get((t.task, t.label), []) for t in terms]
    protocol = [one_per_seed(r for r in runs if r.budget == "paper") for runs in found]
    if all(protocol):
        epochs = min(STUDY_EPOCHS, *(max(len(r.epochs) for r in runs) for runs in protocol))
        chosen = [
            tuple(r.cut(epochs) for r in runs if len(r.epochs) >= epochs) for runs in protocol
        ]
        level: Level = "protocol" if epochs == STUDY_EPOCHS else "partial"
        return level, epochs, "paper", chosen
    shared = set.intersection(*({r.budget for r in runs} - {"paper"} for runs in found))
    for budget in sorted(shared):
        chosen = [one_per_seed(r for r in runs if r.budget == budget) for runs in found]
        epochs = min(len(r.epochs) for runs in chosen for r in runs)
        return "other budget", epochs, budget, [tuple(r.cut(epochs) for r in c) for c in chosen]
    return "none", 0, "", []


def evaluate(comparison: Comparison, index: dict[tuple[str, str], list[Run]]) -> Result:
    terms = merged(comparison.terms)
    level, epochs, budget, chosen = choose_runs(terms, index)
    if level == "none":
        return Result(comparison, level, 0, "", (), None, "no records", "not measured")
    groups = []
    for term, runs in zip(terms, chosen, strict=True):
        kept = tuple(r for r in runs if run_score(r, comparison.score) is not None)
        groups.append((term, kept))
    if any(not runs for _, runs in groups):  # an agent without this score (WGCSL's biases)
        return Result(comparison, "none", 0, "", (), None, "no such score", "not measured")
    values = [(t.weight, [run_score(r, comparison.score) for r in runs]) for t, runs in groups]
    estimate = welch_contrast(values)
    found = outcome(comparison.kind, estimate, comparison.target)
    verdict = verdict_of(found) if level == "protocol" else "inconclusive"
    return Result(comparison, level, epochs, budget, tuple(groups), estimate, found, verdict)


def index_runs(runs: Iterable[Run]) -> dict[tuple[str, str], list[Run]]:
    index: dict[tuple[str, str], list[Run]] = {}
    for run in runs:
        index.setdefault((run.task, run.label), []).append(run)
    return index


# -- what would settle a claim: runs, commands, the planner's cost -------------------------------
def settled(group: tuple[str, str], index: dict[tuple[str, str], list[Run]]) -> bool:
    """Whether every study seed of the group has a counted run of all 50 protocol epochs."""
    runs = index.get(group, [])
    full = {r.seed for r in runs if r.budget == "paper" and len(r.epochs) >= STUDY_EPOCHS}
    return set(STUDY_SEEDS) <= full


def commands(groups: Iterable[tuple[str, str]]) -> list[str]:
    """`gcrl-bench run` commands that make these (task, label) runs at the study's protocol, five
    seeds each, and nothing else: one per window n and set of agents."""
    by_n: dict[int | None, dict[str, set[str]]] = {}
    for task, label in groups:
        agent, n = agent_and_steps(label)
        by_n.setdefault(n, {}).setdefault(task, set()).add(agent)
    lines = []
    for n in sorted(by_n, key=lambda k: k or 0):
        by_agents: dict[tuple[str, ...], list[str]] = {}
        for task in sorted(by_n[n], key=SUITE.index):
            agents = tuple(sorted(by_n[n][task], key=AGENTS.index))
            by_agents.setdefault(agents, []).append(task)
        for agents, tasks in by_agents.items():
            task_text = "suite" if tuple(tasks) == SUITE else ",".join(tasks)
            window = f" --steps {n}" if n is not None else ""
            lines.append(
                f"gcrl-bench run --agent {','.join(agents)} --task {task_text} --budget paper"
                f"{window} --seeds 5 --jobs 2"
            )
    return lines


def planned_seconds(groups: Iterable[tuple[str, str]]) -> float:
    """The planner's estimate (gcrl_bench.run.schedule.estimate_seconds) summed over the five study
    seeds of every group: run time on one core of two."""
    return sum(run_seconds(task, label, seed) for task, label in groups for seed in STUDY_SEEDS)


@functools.cache
def run_seconds(task: str, label: str, seed: int) -> float:
    from gcrl_bench.run.schedule import estimate_seconds  # imports the agents (torch)
    from gcrl_bench.run.specs import RunSpec

    agent, n = agent_and_steps(label)
    n_setting = (("n_steps", str(n)),) if n is not None else ()  # a label's -nN: multi-step
    return estimate_seconds(
        RunSpec(agent=agent, task=task, seed=seed, budget="paper", settings=n_setting)
    )


def cost_text(groups: Sequence[tuple[str, str]]) -> str:
    hours = planned_seconds(groups) / 3600
    return (
        f"{len(groups) * len(STUDY_SEEDS)} runs, {hours:,.0f} run-hours by the planner; about "
        f"{hours / 2:,.0f} h two at a time on 2 cores"
    )


# -- the page --------------------------------------------------------------------------------------
STUDY_NAMES = {
    "her": "HER",
    "mher": "MHER",
    "mher-lambda": "MHER(λ)",
    "mmher": "MMHER",
    "is-mher": "IS-MHER",
    "tmher-lambda": "TMHER(λ)",
    "qr-mher": "QR-MHER",
    "br-mher": "BR-MHER",
    "wgcsl": "WGCSL",
}
STUDY_TASKS = {
    "FetchPickAndPlace": "FetchPickAndPlace-v1",
    "FetchSlide": "FetchSlide-v1",
    "HandReach": "HandReach-v0",
    "HandManipulateBlockRotateXYZ": "HandManipulateBlockRotateXYZ-v0",
    "SawyerReachXYZ": "SawyerReachXYZEnv",
    "SawyerPushAndReachEasy": "SawyerPushAndReachEnvEasy",
    "GridEmpty25": "Simple-MiniGrid-Empty-25x25-v0",
    "GridEmpty50": "Simple-MiniGrid-Empty-50x50-v0",
}


def cell(text: str) -> str:
    """Text in a Markdown table cell: its pipes (|ISB|) escaped."""
    return text.replace("|", "\\|")


def seeds_text(seeds: Sequence[int]) -> str:
    return "111-555" if tuple(seeds) == STUDY_SEEDS else ", ".join(map(str, seeds))


def signed(x: float) -> str:
    return ("+" if x >= 0 else "") + fmt(x) if not math.isnan(x) else "n/a"


def estimate_text(result: Result) -> str:
    e = result.estimate
    if e is None:
        return ""
    show = signed if result.comparison.kind == "greater" or result.comparison.target == 0 else fmt
    interval = "" if math.isnan(e.low) else f" [{show(e.low)}, {show(e.high)}]"
    return show(e.value) + interval


def runs_text(result: Result) -> str:
    """The runs compared: seeds, epochs and budget, the records and their commits."""
    seeds = {tuple(r.seed for r in runs) for _, runs in result.groups}
    if len(seeds) == 1:
        seed_part = f"seeds {seeds_text(next(iter(seeds)))}"
    else:
        seed_part = "; ".join(
            f"{t.label} seeds {seeds_text([r.seed for r in runs])}" for t, runs in result.groups
        )
    if result.level == "other budget":
        epochs = f"{result.epochs} epochs of the {result.budget} budget"
    else:
        epochs = f"{result.epochs} of {STUDY_EPOCHS} epochs of the protocol"
    runs = [r for _, group in result.groups for r in group]
    commits = sorted({r.commit[:7] for r in runs})
    return (
        f"{seed_part}; {epochs}; {sources_text({r.source for r in runs})} at {', '.join(commits)}"
    )


def sources_text(sources: Iterable[str]) -> str:
    """Record paths, those of one folder under it: `leaderboard/submissions/quick/ her.json,
    wgcsl.json`."""
    by_folder: dict[str, list[str]] = {}
    for source in sorted(sources):
        folder, _, name = source.rpartition("/")
        if name.endswith(".json"):
            by_folder.setdefault(folder + "/", []).append(name)
        else:
            by_folder.setdefault(source, [])
    return "; ".join(f"{k} {', '.join(v)}".strip() for k, v in by_folder.items())


def means_text(result: Result) -> str:
    score = result.comparison.score
    return "; ".join(
        f"{t.label} {fmt(float(np.mean([run_score(r, score) for r in runs])))}"
        for t, runs in result.groups
    )


def verdict_text(result: Result) -> str:
    return f"{result.verdict} ({result.reason})" if result.reason else result.verdict


def counts(results: Sequence[Result]) -> str:
    found = [sum(r.verdict == v for r in results) for v in VERDICTS]
    return " / ".join(map(str, found))


def claim_section(
    claim: Claim, results: Sequence[Result], index: dict, stale: Sequence[tuple[str, str, int]]
) -> list[str]:
    verdict = claim_verdict([r.verdict for r in results])
    measured = [r for r in results if r.level != "none"]
    lines = [
        f"### {claim.id}",
        "",
        f"> {claim.quote}",
        "",
        f"Sect. {claim.section}; {claim.kind}. Tested as: {claim.tested_as}; at the study's "
        f"protocol, {claim.epochs} epochs, seeds {seeds_text(claim.seeds)}.",
        "",
        f"**Verdict: {verdict}.** Comparisons (reproduced / contradicted / inconclusive / not "
        f"measured): {counts(results)}.",
        "",
    ]
    if measured:
        header = [
            "comparison",
            "score",
            "runs",
            "mean per agent",
            "estimate [95%]",
            "interval lies",
            "verdict",
        ]
        rows = [
            [
                cell(text)
                for text in (
                    r.comparison.text,
                    SHORT[r.comparison.score],
                    runs_text(r),
                    means_text(r),
                    estimate_text(r),
                    r.found,
                    verdict_text(r),
                )
            ]
            for r in measured
        ]
        lines += md_table(header, rows) + [""]
    missing = [g for g in claim.groups if not settled(g, index)]
    if listed := stale_text(stale, claim.groups):
        lines += [
            f"Stale records of its runs exist ({shown(STALE)}, made before {BOUNDARY}; "
            f"not evidence): {listed}.",
            "",
        ]
    if missing:
        lines += settling(missing, "To settle it, the runs")
    return lines


def settling(missing: Sequence[tuple[str, str]], opening: str) -> list[str]:
    """The commands that would make the `missing` runs, and their planned cost."""
    return [
        f"{opening} at the study's protocol that no counted record holds "
        f"({len(missing)} agent-task pairs, five seeds each):",
        "",
        "```bash",
        *commands(missing),
        "```",
        "",
        f"Planned: {cost_text(missing)}.",
        "",
    ]


def stale_text(stale: Sequence[tuple[str, str, int]], groups: Sequence[tuple[str, str]]) -> str:
    """The stale runs of these groups, by task: `FetchSlide: her, br-mher-n3 (seed 111)`."""
    seeds: dict[tuple[str, str], list[int]] = {}
    for task, label, seed in stale:
        if (task, label) in groups:
            seeds.setdefault((task, label), []).append(seed)
    by_task: dict[str, list[str]] = {}
    for task, label in sorted(seeds, key=group_order):
        said = ", ".join(map(str, sorted(seeds[task, label])))
        by_task.setdefault(task, []).append(f"{label} (seed {said})")
    return "; ".join(f"{task}: {', '.join(labels)}" for task, labels in by_task.items())


def intro(evidence: Evidence) -> list[str]:
    excluded = evidence.excluded
    agents = md_table(
        ["study", "suite label"],
        [[STUDY_NAMES[a], a if a in ONE_STEP else f"{a}-nN"] for a in AGENTS],
    )
    tasks = md_table(["study", "suite"], [[STUDY_TASKS[t], t] for t in SUITE])
    lines = [
        "# The study's results claims against the suite's records",
        "",
        f"Generated by `{COMMAND}` from the committed records; do not edit by hand. "
        f"`{COMMAND} --check` exits 1, naming the parts, where this page is stale against the "
        "records, and a test (tests/test_claims.py) fails then.",
        "",
        "Each results claim of the study's text (the supplementary material of *Bias Resilient "
        "Multi-Step Off-Policy Goal-Conditioned Reinforcement Learning*, Sect. A to D) is quoted "
        "with its section, read as comparisons of the suite's runs, and given a verdict. The "
        'paragraph of Sect. D.1 that begins "Furthermore" says D.1-9 to D.1-14 again in other '
        "words; they are listed once. Explanations the text offers (IS-MHER's low policy "
        "entropy, the causes of shifting bias) and the background of Sect. A but for one "
        "measured claim (A.3-1) are not results claims.",
        "",
        "## Verdicts",
        "",
        "- **reproduced**: every comparison of the claim holds at the study's protocol (the "
        "paper budget, all 50 epochs): its 95% interval lies above 0, or inside the claimed "
        f"value +- {MARGIN:.2f}.",
        "- **contradicted**: at least one comparison fails at the study's protocol: its interval "
        f'lies below 0, or outside the value +- {MARGIN:.2f}. The claims say "consistently" '
        'and "across all cases", so one failing comparison contradicts the claim.',
        "- **inconclusive**: neither: an interval across 0 or across the band's edge, fewer than "
        "2 seeds of an agent, comparisons not measured beside measured ones, or records that "
        "are partial or of another budget (below).",
        "- **not measured**: no counted record holds the runs of any of its comparisons; the "
        "claim's section gives the `gcrl-bench run` commands that would measure it and the "
        "planner's cost.",
        "",
        "## How a comparison is measured",
        "",
        "A run's scores:",
        "",
        *[f"- **{SHORT[k]}**: {v}." for k, v in SCORES.items()],
        "",
        'The text\'s "performance" and "success" are read as final success, its "learning '
        'efficiency" as mean success; each comparison names its score.',
        "",
        "A comparison is a weighted sum of agents' mean scores over seeds. `A > B` is mean(A) - "
        "mean(B) (for |ISB|, |TSB| and fall, where lower is better, `A < B` is mean(B) - "
        "mean(A)); `A = v` is mean(A); `A = B` is mean(A) - mean(B); a lead that grows from n1 "
        "to n2 is (A - the mean of the others) at n2 minus the same at n1. Its 95% interval is "
        "Welch's t interval: the variance sum_k w_k^2 s_k^2 / n_k over the agents k (weight w_k, "
        "seeds' sample standard deviation s_k, n_k seeds; independent runs), with the "
        "Welch-Satterthwaite degrees of freedom; seeds that agree exactly give an interval of "
        f'width 0. "Around v" and "the same as" are read as within {MARGIN:.2f} of a '
        "success rate, the resolution of a value read off a plot. The scores read success "
        "from the test episodes of each epoch, as the study's figures do.",
        "",
        "The study's agents and tasks by the suite's names (N: the window n of the claim; the "
        "study ran n = 3, 5, 7 on the robotics tasks, 3, 5, 10 on the grid):",
        "",
        *agents,
        "",
        *tasks,
        "",
        "## Which records count",
        "",
        f"- Made by today's code: a record counts where its code commit is {BOUNDARY} or later "
        "(by this checkout's git history) and unmodified, run with the study's serial fp32 loop "
        f"(no `--overlap`, `--compile` or bf16). Records made before {BOUNDARY}, which changed "
        "the goal statistics, are stale (benchmarks/results/stale): a claim's section says "
        "where stale records of its runs exist, and uses none of their numbers.",
        "- Finished runs of the study's seeds (111 to 555) only.",
        "- The study's protocol, all 50 epochs: a verdict. The protocol cut short (the lite "
        "track's 10 epochs of FetchPickAndPlace): **partial**, inconclusive, its interval shown. "
        "A run's first 10 epochs do not settle its 50: the curves still rise at epoch 10, and an "
        "agent that leaves its floor later can end higher, so the order of agents at epoch 10 is "
        "not the order the study's figures show at 50. A run of more epochs is compared cut to "
        "the fewest epochs every agent of the comparison reaches.",
        "- Another budget (the quick track's: 5 epochs of 5 cycles, 30 test episodes): "
        "**other budget**, inconclusive, its interval shown. It trains 25 cycles where the "
        "protocol trains 500 (Sawyer) or 2,500 (Fetch, Hand), so it cannot test a claim made at "
        "the protocol; it is used only where every agent of a comparison lacks protocol records "
        "(of the study's tasks it holds SawyerReachXYZ, at n = 3).",
        "- A comparison is measured at the best of these levels that all its agents share.",
        "",
        "Sources read:",
        "",
        *[f"- {line}" for line in evidence.sources],
        "",
        f"Records read and not counted: {len(excluded)}" + (":" if excluded else "."),
        "",
        *[f"- {line}" for line in excluded],
        *([""] if excluded else []),
        "Costs are the project's planner's: "
        "`gcrl_bench.run.schedule.estimate_seconds(RunSpec(...))` "
        "summed over the runs (each run on one core while a second shares the machine), "
        "halved for two runs at a time on 2 cores (`--jobs 2`). They count every run from its "
        "first epoch; a results folder that holds a shorter run's checkpoint continues it to 50 "
        "epochs for less.",
        "",
    ]
    return lines


def summary(claims: Sequence[Claim], results: dict[str, list[Result]]) -> list[str]:
    rows = [
        [
            c.id,
            c.section.split(" ")[0],
            c.kind,
            cell(c.tested_as),
            claim_verdict([r.verdict for r in results[c.id]]),
            counts(results[c.id]),
        ]
        for c in claims
    ]
    header = ["claim", "sect.", "kind", "tested as", "verdict", "R / C / I / N"]
    totals = [
        sum(claim_verdict([r.verdict for r in results[c.id]]) == v for c in claims)
        for v in VERDICTS
    ]
    said = ", ".join(f"{n} {v}" for n, v in zip(totals, VERDICTS, strict=True))
    return [
        "## Summary",
        "",
        f"{len(claims)} claims: {said}. R / C / I / N: the claim's comparisons reproduced, "
        "contradicted, inconclusive, not measured.",
        "",
        *md_table(header, rows),
        "",
    ]


def settle_all(claims: Sequence[Claim], index: dict) -> list[str]:
    missing = sorted(
        {g for c in claims for g in c.groups if not settled(g, index)}, key=group_order
    )
    if not missing:
        return []
    return ["## Settling every claim", "", *settling(missing, "The runs the claims need")]


def render(evidence: Evidence, claims: Sequence[Claim] = CLAIMS) -> str:
    index = index_runs(evidence.runs)
    results = {c.id: [evaluate(k, index) for k in c.comparisons] for c in claims}
    lines = intro(evidence) + summary(claims, results) + ["## Claims", ""]
    for claim in claims:
        lines += claim_section(claim, results[claim.id], index, evidence.stale)
    lines += settle_all(claims, index)
    return "\n".join(lines).rstrip() + "\n"


# -- the command -----------------------------------------------------------------------------------
def parts(page: str) -> dict[str, str]:
    """The page by its headings: heading -> the text under it (the top before any heading)."""
    found: dict[str, list[str]] = {"(top)": []}
    current = "(top)"
    for line in page.splitlines():
        if line.startswith("#"):
            current = line.lstrip("#").strip()
            found[current] = []
        found[current].append(line)
    return {k: "\n".join(v) for k, v in found.items()}


def stale_parts(written: str, fresh: str) -> list[str]:
    """The headings whose text differs between the written page and the fresh one."""
    old, new = parts(written), parts(fresh)
    return [k for k in dict.fromkeys([*new, *old]) if old.get(k) != new.get(k)]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 where the page is stale against the records",
    )
    parser.add_argument("--out", type=Path, default=PAGE, help="the page (default: %(default)s)")
    parser.add_argument(
        "--submissions",
        type=Path,
        default=SUBMISSIONS,
        help="folder of <track>/*.json submission files (default: %(default)s)",
    )
    parser.add_argument(
        "--results",
        type=Path,
        action="append",
        help="a results folder to read, repeatable (default: benchmarks/results/lite)",
    )
    args = parser.parse_args(argv)
    evidence = load_evidence(args.submissions, args.results or RESULTS, STALE)
    page = render(evidence)
    if args.check:
        if not args.out.exists():
            print(f"{shown(args.out)} is missing; write it with {COMMAND}", file=sys.stderr)
            return 1
        differ = stale_parts(args.out.read_text(), page)
        if differ:
            print(
                f"{shown(args.out)} is stale against the records in: {'; '.join(differ)}. "
                f"Write it again with {COMMAND}",
                file=sys.stderr,
            )
            return 1
        print(f"{shown(args.out)} is current")
        return 0
    args.out.write_text(page)
    print(f"wrote {shown(args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
