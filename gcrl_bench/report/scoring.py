"""Scores from final success rates: per-task intervals over seeds and rliable aggregates.

Pure functions over numbers and arrays; nothing here reads records (report.document does).
Score arrays follow rliable: one array per agent of shape (runs, tasks), runs being seeds.
Success rates lie in [0, 1] already, so they are the normalized scores as they are.

rliable 1.2.0 draws its bootstrap resamples from numpy's global generator whatever random_state
it is given (its StratifiedBootstrap calls np.random.choice), so every bootstrap here runs inside
`seeded(seed)`, which seeds the global generator and puts its state back afterwards. Each agent
(and each pair) is bootstrapped from the same seed, so its interval does not depend on which
other agents the results hold.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
BOOTSTRAP_SEED = 0
METRICS = ("IQM", "Mean", "Median", "Optimality Gap")  # the order of aggregate_scores' values
TAUS = np.linspace(0.0, 1.0, 101)  # performance-profile thresholds on the success rate


# -- per task: mean and interval over seeds -------------------------------------------------------
@dataclass(frozen=True)
class Interval:
    mean: float
    low: float  # nan when there are fewer than two values
    high: float
    n: int


def seed_interval(
    values: Sequence[float],
    confidence: float = CONFIDENCE,
    bounds: tuple[float, float] | None = (0.0, 1.0),
) -> Interval:
    """The mean of `values` (one per seed) and its Student-t confidence interval.

    mean +- t_{(1+c)/2, n-1} * s / sqrt(n), s the sample standard deviation; the t quantile is
    large for few seeds (12.7 for two, 4.3 for three), so the interval is wide, as it should be.
    Clipped to `bounds` (a success rate's [0, 1]). Fewer than two values give no interval (nan).
    """
    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], float)  # [n]
    n = x.size
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    if n < 2:
        return Interval(mean, math.nan, math.nan, n)
    half = float(stats.t.ppf((1 + confidence) / 2, n - 1) * x.std(ddof=1) / math.sqrt(n))
    low, high = mean - half, mean + half
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return Interval(mean, low, high, n)


def mean_or_nan(values: Sequence[float | None]) -> float:
    """The mean of the values that exist (a bias metric is None where its group was empty)."""
    x = [v for v in values if v is not None and not math.isnan(v)]
    return float(np.mean(x)) if x else math.nan


# -- score arrays of shape (runs, tasks) ----------------------------------------------------------
@dataclass
class ScoreTable:
    """Final scores on the tasks every agent has, one (runs, tasks) array per agent."""

    tasks: list[str]
    scores: dict[str, np.ndarray]  # agent -> [runs, tasks]
    seeds: dict[str, list[int]]  # agent -> the seeds that are its runs, in row order
    left_out: list[str] = field(default_factory=list)  # what the arrays do not hold, and why


def final_scores(finals: Mapping[tuple[str, str], Mapping[int, float]]) -> ScoreTable:
    """Arrays of shape (runs, tasks) per agent from {(task, agent): {seed: final score}}.

    The aggregates compare agents on one set of tasks and need every agent's runs on every task,
    so the arrays hold the tasks that every agent has a run on, and, per agent, the seeds it has
    on all of those tasks. Whatever that leaves out is named in `left_out`.
    """
    tasks = sorted({task for task, _ in finals})
    agents = sorted({agent for _, agent in finals})
    left_out = []
    common = [t for t in tasks if all(finals.get((t, a)) for a in agents)]
    for task in tasks:
        if task not in common:
            missing = [a for a in agents if not finals.get((task, a))]
            left_out.append(f"task {task}: no finished run of {', '.join(missing)}")
    scores, seeds = {}, {}
    for agent in agents:
        if not common:
            break
        shared = sorted(set.intersection(*(set(finals[(t, agent)]) for t in common)))
        for task in common:
            extra = sorted(set(finals[(task, agent)]) - set(shared))
            if extra:
                left_out.append(
                    f"{agent} on {task}: seed(s) {', '.join(map(str, extra))}, not run on "
                    "every other task"
                )
        if not shared:
            left_out.append(f"agent {agent}: no seed finished on every task")
            continue
        seeds[agent] = shared
        scores[agent] = np.array([[finals[(t, agent)][s] for t in common] for s in shared], float)
    return ScoreTable(common, scores, seeds, left_out)


# -- rliable aggregates with stratified-bootstrap intervals ----------------------------------------
@contextlib.contextmanager
def seeded(seed: int) -> Iterator[np.random.RandomState]:
    """Seeds numpy's global generator (which rliable's bootstrap draws from) for the block, then
    restores its previous state; yields a RandomState of the same seed for `random_state`."""
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch deprecates random_state, which rliable passes on
            warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)
            yield np.random.RandomState(seed)
    finally:
        np.random.set_state(saved)


def aggregate_scores(scores: np.ndarray) -> np.ndarray:
    """IQM, mean, median and optimality gap (threshold 1, full success) of a [runs, tasks] array."""
    from rliable import metrics  # heavy (scipy, arch): loaded for the aggregates only

    return np.array(
        [
            metrics.aggregate_iqm(scores),
            metrics.aggregate_mean(scores),
            metrics.aggregate_median(scores),
            metrics.aggregate_optimality_gap(scores, 1.0),
        ]
    )


def aggregate_intervals(
    scores: Mapping[str, np.ndarray], reps: int, seed: int = BOOTSTRAP_SEED
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Point estimates [4] and 95% stratified-bootstrap (percentile) intervals [2, 4] of
    `aggregate_scores` (order METRICS) per agent; each agent is bootstrapped from `seed`."""
    from rliable import library  # heavy (scipy, arch): loaded for the aggregates only

    points, intervals = {}, {}
    for agent, x in scores.items():  # x: [runs, tasks]
        with seeded(seed) as random_state:
            p, ci = library.get_interval_estimates(
                {agent: x}, aggregate_scores, reps=reps, random_state=random_state
            )
        points[agent], intervals[agent] = p[agent], ci[agent]
    return points, intervals


def score_distribution(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """The fraction of runs (over all tasks) with a score above each tau [len(taus)]: rliable's
    default profile (library.score_distributions), in one vectorized step."""
    return (scores.reshape(-1, 1) > np.asarray(taus)[None, :]).mean(axis=0)


def performance_profiles(
    scores: Mapping[str, np.ndarray], reps: int, seed: int = BOOTSTRAP_SEED, taus: np.ndarray = TAUS
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Score distributions (fraction of runs with a score above tau) [len(taus)] and their 95%
    stratified-bootstrap bands [2, len(taus)] per agent."""
    from rliable import library  # heavy (scipy, arch): loaded for the aggregates only

    profiles, bands = {}, {}
    for agent, x in scores.items():
        with seeded(seed):  # create_performance_profile takes no random_state
            p, ci = library.create_performance_profile(
                {agent: x}, taus, custom_profile_func=score_distribution, reps=reps
            )
        profiles[agent], bands[agent] = p[agent], ci[agent]
    return profiles, bands


def improvement_probability(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) averaged over tasks: rliable's metrics.probability_of_improvement, vectorized.

    Per task the Mann-Whitney U of X's runs over Y's, (#{x > y} + #{x = y} / 2) / (n_x n_y), which
    is what rliable computes with scipy's mannwhitneyu, one task at a time and about a hundred
    times slower (tests/test_report.py checks they agree).
    """
    x, y = scores_x[:, None, :], scores_y[None, :, :]  # [n_x, 1, tasks], [1, n_y, tasks]
    wins = (x > y).mean(axis=(0, 1)) + 0.5 * (x == y).mean(axis=(0, 1))  # [tasks]
    return float(wins.mean())


def improvement_intervals(
    scores: Mapping[str, np.ndarray],
    pairs: Sequence[tuple[str, str]],
    reps: int,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[dict[tuple[str, str], float], dict[tuple[str, str], np.ndarray]]:
    """P(X > Y) and its 95% stratified independent-bootstrap interval [2] for each pair."""
    from rliable import library  # heavy (scipy, arch): loaded for the aggregates only

    points, intervals = {}, {}
    for x, y in pairs:
        with seeded(seed) as random_state:
            p, ci = library.get_interval_estimates(
                {"pair": (scores[x], scores[y])},
                lambda a, b: np.array([improvement_probability(a, b)]),
                reps=reps,
                random_state=random_state,
            )
        points[(x, y)], intervals[(x, y)] = float(p["pair"][0]), ci["pair"][:, 0]
    return points, intervals


# -- curves over epochs ---------------------------------------------------------------------------
def curve_band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds and the band from the lowest to the highest seed, per epoch.

    curves: [runs, epochs], nan where a value is missing. Returns three [epochs] arrays.
    """
    with warnings.catch_warnings():  # an epoch where every seed is nan stays nan
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(curves, 0), np.nanmin(curves, 0), np.nanmax(curves, 0)
