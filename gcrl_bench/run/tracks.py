"""Leaderboard tracks: which tasks, budget and seeds a submission runs, and how it is scored.

A track is data: one entry in TRACKS. A new track is one more line; validation, the board and
verification read everything they need from here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gcrl_bench.envs import UnknownNameError, resolve_tasks
from gcrl_bench.run.budgets import Budget, get_budget

STUDY_SEEDS = (111, 222, 333, 444, 555)

Score = Literal["final", "auc"]
SCORE_LABELS = {"final": "final success rate", "auc": "mean success rate over epochs"}
SCORES: dict[str, str] = {
    "final": "final success: the test success rate of a run's last epoch",
    "auc": "mean success over the epochs (the area under the success curve): how soon an agent "
    "learns, where final success saturates",
}


@dataclass(frozen=True)
class Track:
    name: str
    suite: str  # its tasks as `gcrl-bench run --task` takes them: a suite name or a,b
    budget: str  # a budget of gcrl_bench.run.budgets.BUDGETS
    seeds: tuple[int, ...]  # exactly these seeds on every task
    score: Score
    about: str
    epochs: int | None = None  # the budget's first epochs only; None: all of them

    @property
    def budget_text(self) -> str:
        """ "paper", or "paper (first 10 epochs)"."""
        return self.budget + (f" (first {self.epochs} epochs)" if self.epochs else "")

    @property
    def score_label(self) -> str:
        return SCORE_LABELS[self.score]

    @property
    def tasks(self) -> tuple[str, ...]:
        return tuple(resolve_tasks(self.suite))

    def resolved_budget(self) -> Budget:
        budget = get_budget(self.budget)
        return dataclasses.replace(budget, epochs=self.epochs) if self.epochs else budget

    def budget_record(self) -> dict:
        """The budget as a run's config.json records it."""
        return dataclasses.asdict(self.resolved_budget())

    def command(self, agent: str = "NAME") -> str:
        """The command that runs a submission for this track."""
        seeds = ",".join(map(str, self.seeds))
        epochs = f" --set epochs={self.epochs}" if self.epochs else ""
        return (
            f"gcrl-bench run --agent {agent} --task {self.suite} --budget {self.budget}"
            f"{epochs} --seeds {seeds}"
        )


TRACKS: dict[str, Track] = {
    track.name: track
    for track in (
        Track("paper", "suite", "paper", STUDY_SEEDS, "final", "the study's protocol"),
        Track(
            "lite",
            "FetchPickAndPlace",
            "paper",
            STUDY_SEEDS,
            "auc",
            "the study's protocol on one task that separates the agents early",
            epochs=10,
        ),
        Track("quick", "quick", "quick", STUDY_SEEDS, "auc", "minutes per run on two cores"),
        Track("smoke", "FetchReach", "smoke", (111, 222), "auc", "seconds per run; tests only"),
    )
}
LISTED = ("paper", "lite", "quick")  # the tracks the public board always shows, pending or not


def get_track(name: str) -> Track:
    try:
        return TRACKS[name]
    except KeyError:
        raise UnknownNameError("track", name, list(TRACKS)) from None


def run_score(track: Track, success_curve: Sequence[float]) -> float:
    """A run's score on its track, from its success rate after each epoch."""
    if track.score == "final":
        return float(success_curve[-1])
    return float(np.mean(success_curve))
