"""Budgets: how much a run trains and tests. A budget never changes the algorithm."""

from __future__ import annotations

from dataclasses import dataclass

from gcrl_bench.envs import TaskSpec, UnknownNameError


@dataclass(frozen=True)
class Budget:
    name: str
    epochs: int
    cycles_per_epoch: int | None  # None: the task's own (50 Fetch/Hand, 10 Sawyer/grid)
    episodes_per_cycle: int
    batches_per_cycle: int
    test_episodes: int
    max_random_episodes: int | None = None  # caps the agent's random episodes (smoke tests only)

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
    "paper": Budget("paper", epochs=50, cycles_per_epoch=None, episodes_per_cycle=12,
                    batches_per_cycle=40, test_episodes=120),
    # learns the quick suite's tasks (FetchReach, SawyerReachXYZ) in minutes on two cores
    "quick": Budget("quick", epochs=5, cycles_per_epoch=5, episodes_per_cycle=12,
                    batches_per_cycle=40, test_episodes=30),
    # seconds: exercises every code path, learns nothing
    "smoke": Budget("smoke", epochs=2, cycles_per_epoch=2, episodes_per_cycle=2,
                    batches_per_cycle=2, test_episodes=2, max_random_episodes=2),
}  # fmt: skip


def get_budget(name: str) -> Budget:
    try:
        return BUDGETS[name]
    except KeyError:
        raise UnknownNameError("budget", name, list(BUDGETS)) from None
