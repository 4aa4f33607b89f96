"""The board's standings as data: per track the ranked rows, their estimates and verification,
and the notes that say in words what the tables show (the Markdown and HTML pages both read them).
"""

from __future__ import annotations

from dataclasses import dataclass

from gcrl_bench.report.tables import fmt_estimate
from gcrl_bench.run.tracks import SCORE_LABELS, SCORES, Track

SELF_REPORTED = "self-reported"  # the verified cell of an entry no replay has verified


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float  # nan: no interval
    high: float

    def __str__(self) -> str:
        return fmt_estimate(self.value, self.low, self.high)


@dataclass(frozen=True)
class Verification:
    """How much of a submission a recorded replay confirmed: so many of its runs, each for its
    first so many epochs, with identical records."""

    runs: int
    total_runs: int
    epochs: int  # the fewest any replayed run was replayed for
    total_epochs: int
    setup: str  # what replayed them: "torch 2.13.0+cpu, mujoco 3.3.0, numpy 2.4.6, AVX2 kernels"
    exact: bool = True  # every replayed run came back identical, not only within tolerances

    @property
    def coverage(self) -> str:
        """The board's cell: yes for every run to its last epoch, else the share replayed; with
        "within tolerances" where some came back close rather than identical."""
        if (self.runs, self.epochs) == (self.total_runs, self.total_epochs):
            share = "yes"
        else:
            share = f"{self.runs}/{self.total_runs} runs, {self.epochs}/{self.total_epochs} epochs"
        return share if self.exact else f"{share} (within tolerances)"

    @property
    def share(self) -> float:
        """The share of the submission's run-epochs that the replay made again."""
        return self.runs * self.epochs / (self.total_runs * self.total_epochs)

    def __str__(self) -> str:
        return (
            f"{self.runs} of {self.total_runs} runs x {self.epochs} of {self.total_epochs} "
            f"epochs ({self.setup})"
        )


@dataclass(frozen=True)
class Row:
    """One submission on its track's table."""

    rank: int
    name: str
    label: str
    agent: str
    authors: tuple[str, ...]
    link: str
    description: str
    seeds: int  # runs per task in the aggregates
    aggregates: dict[str, Estimate]  # scoring.METRICS -> estimate
    tasks: dict[str, Estimate]  # task -> mean score over seeds and its interval
    isb: float  # mean over tasks of the per-task mean final ISB; nan without a Q function
    tsb: float
    verified: Verification | None

    @property
    def verified_cell(self) -> str:
        """The board's verified cell: yes, the share a replay made again, or self-reported."""
        return self.verified.coverage if self.verified else SELF_REPORTED


@dataclass(frozen=True)
class TrackBoard:
    track: Track
    rows: tuple[Row, ...]  # verified ones first, each group ranked by IQM
    pending: tuple[str, ...]  # built-in agents with no submission on this track yet

    def plot(self, kind: str) -> str:
        return f"plots/{self.track.name}-{kind}.png"


@dataclass(frozen=True)
class Board:
    tracks: tuple[TrackBoard, ...]  # those with submissions first; listed ones, then others
    reps: int
    seed: int


def track_note(board: TrackBoard) -> str:
    """A track's own lines: what it runs and what it ranks by (`shared_note` says the rest)."""
    track = board.track
    seeds = ", ".join(map(str, track.seeds))
    return (
        f"{track.about.capitalize()}: {', '.join(track.tasks)} at the {track.budget_text} "
        f"budget, seeds {seeds}. Ranked by the IQM of {SCORE_LABELS[track.score]}."
    )


def shared_note(reps: int, seed: int) -> str:
    """What every track's table shows, in words: said once on the page."""
    return (
        f"Each track ranks its submissions by one score: {SCORES['final']}, or "
        f"{SCORES['auc']}. IQM, mean, median and optimality gap (the mean shortfall from a "
        "score of 1; lower is better) are rliable's aggregates over every run, with 95% "
        f"stratified-bootstrap intervals ({reps} resamples, numpy seeded with {seed}). A task's "
        "column is the mean score over seeds with its 95% Student-t interval. ISB and TSB are "
        "the shooting and shifting biases of the last epoch's test episodes, averaged over "
        "seeds, then over tasks, so biases of opposite sign can cancel; they also reflect where "
        "a critic started (WGCSL's near -T), so read them with the success rate, not as a "
        "ranking (docs/metrics.md); n/a for agents without a Q function. Verified: yes where "
        "`gcrl-bench leaderboard verify` replayed every run of the submission to its last epoch "
        "with identical epoch records (wall times aside) or, on other CPU kernels, within the "
        "tolerance check's bounds, otherwise the share of runs and epochs it replayed; what is "
        f"not replayed is as submitted. {SELF_REPORTED.capitalize()}: no replay has verified it; "
        "such an entry ranks below every verified one. A replay shows that the code makes the "
        "records from the track's seeds; it cannot rule out a seed (or a setting) picked from "
        "many tries."
    )


def pending_note(tb: TrackBoard) -> str:
    if not tb.pending:
        return ""
    return (
        f"Pending, no submission yet: {', '.join(tb.pending)}. Their runs: "
        f"`{tb.track.command()}`, then `gcrl-bench submit RESULTS --track {tb.track.name} ...`."
    )
