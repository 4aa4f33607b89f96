"""Budgets: how much a run trains and tests. A budget never changes the algorithm."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from gcrl_bench.envs import TaskSpec, UnknownNameError
from gcrl_bench.run.settings import parse_value  # the agents' settings read the same way

_OPTIONAL = ("cycles_per_epoch", "max_random_episodes")  # None has a meaning for these
_LEAST = {
    "epochs": 1,
    "cycles_per_epoch": 1,
    "episodes_per_cycle": 1,
    "batches_per_cycle": 1,
    "test_episodes": 1,
    "max_random_episodes": 0,
}


@dataclass(frozen=True)
class Budget:
    name: str
    epochs: int
    cycles_per_epoch: int | None  # None: the task's own (50 Fetch/Hand, 10 Sawyer/grid)
    episodes_per_cycle: int
    batches_per_cycle: int
    test_episodes: int
    max_random_episodes: int | None = None  # caps the agent's random episodes (smoke tests only)

    def __post_init__(self) -> None:
        for key, least in _LEAST.items():
            value = getattr(self, key)
            if value is None and key in _OPTIONAL:
                continue
            # a bool is an int to Python, but never a count
            if not isinstance(value, int) or isinstance(value, bool) or value < least:
                valid = f"give a whole number of at least {least}"
                valid += " or none" if key in _OPTIONAL else ""
                raise ValueError(f"budget {self.name}: {key}={value!r} is out of range, {valid}")

    def cycles(self, spec: TaskSpec) -> int:
        return self.cycles_per_epoch or spec.cycles_per_epoch

    def counts_after(self, epoch: int, spec: TaskSpec, random_episodes: int) -> tuple[int, int]:
        """(env steps, updates) a run has made after `epoch` epochs: the trainer collects whole
        rounds of `episodes_per_cycle` episodes, the random ones included, of T steps each."""
        if self.max_random_episodes is not None:
            random_episodes = min(random_episodes, self.max_random_episodes)
        rounds = -(-random_episodes // self.episodes_per_cycle) + epoch * self.cycles(spec)
        updates = epoch * self.cycles(spec) * self.batches_per_cycle
        return rounds * self.episodes_per_cycle * spec.horizon, updates


BUDGETS = {
    # the study's protocol (Table 1)
    "paper": Budget(
        "paper",
        epochs=50,
        cycles_per_epoch=None,
        episodes_per_cycle=12,
        batches_per_cycle=40,
        test_episodes=120,
    ),
    # learns the quick suite's tasks (FetchReach, SawyerReachXYZ) in minutes on two cores
    "quick": Budget(
        "quick",
        epochs=5,
        cycles_per_epoch=5,
        episodes_per_cycle=12,
        batches_per_cycle=40,
        test_episodes=30,
    ),
    # seconds: every step of a serial run but a resume, learns nothing
    "smoke": Budget(
        "smoke",
        epochs=2,
        cycles_per_epoch=2,
        episodes_per_cycle=2,
        batches_per_cycle=2,
        test_episodes=2,
        max_random_episodes=2,
    ),
}

FIELDS = tuple(f.name for f in dataclasses.fields(Budget) if f.name != "name")  # --set keys


def get_budget(name: str) -> Budget:
    try:
        return BUDGETS[name]
    except KeyError:
        raise UnknownNameError("budget", name, list(BUDGETS)) from None


def with_settings(budget: Budget, settings: dict[str, str]) -> Budget:
    """The budget with `--set` fields applied (typed text, checked by Budget itself)."""
    values = {
        key: parse_value(key, text, int, optional=key in _OPTIONAL)
        for key, text in settings.items()
    }
    return dataclasses.replace(budget, **values)
