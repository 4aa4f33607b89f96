"""The training loop: random episodes, then epochs of cycles (collect, store, train), then tests."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from gcrl_bench.baselines.agent import Agent
from gcrl_bench.budgets import Budget
from gcrl_bench.collect import Rollout, collect
from gcrl_bench.envs import GoalTask, make


@dataclass
class EpochRecord:
    epoch: int  # 1-based
    success_rate: float  # fraction of deterministic test episodes successful at their last step
    env_steps: int  # training env steps so far, random episodes included
    updates: int  # gradient steps so far
    wall_time: float  # seconds spent in this run so far
    train: dict[str, float] = field(default_factory=dict)  # mean losses of the epoch's updates


def seeded_envs(task: str, count: int, seed: int) -> list[GoalTask]:
    return [make(task, seed=seed + i) for i in range(count)]


def test_rollouts(envs: list[GoalTask], agent: Agent, episodes: int) -> list[Rollout]:
    """Enough rounds of greedy episodes over `envs` to give at least `episodes` of them."""
    return [collect(envs, agent, "greedy") for _ in range(math.ceil(episodes / len(envs)))]


def train(
    agent: Agent,
    budget: Budget,
    seed: int,
    on_epoch: Callable[[EpochRecord, list[Rollout]], None] | None = None,
) -> list[EpochRecord]:
    """Trains `agent` on its task for `budget` and returns one record per epoch."""
    spec = agent.spec
    start = time.perf_counter()
    train_envs = seeded_envs(spec.name, budget.episodes_per_cycle, seed * 1000)
    test_envs = seeded_envs(spec.name, min(budget.test_episodes, 12), seed * 1000 + 500)
    E = len(train_envs)

    random_episodes = agent.config.random_episodes
    if budget.max_random_episodes is not None:
        random_episodes = min(random_episodes, budget.max_random_episodes)
    env_steps = updates = 0
    for _ in range(math.ceil(random_episodes / E)):
        agent.store(collect(train_envs, agent, "random").episodes)
        env_steps += E * spec.horizon

    records = []
    for epoch in range(1, budget.epochs + 1):
        stats: dict[str, list[float]] = {}
        for _ in range(budget.cycles(spec)):
            agent.store(collect(train_envs, agent, "explore").episodes)
            env_steps += E * spec.horizon
            for key, value in agent.train(budget.batches_per_cycle).items():
                stats.setdefault(key, []).append(value)
            updates += budget.batches_per_cycle
        tests = test_rollouts(test_envs, agent, budget.test_episodes)
        success = np.concatenate([r.success for r in tests])[: budget.test_episodes]
        record = EpochRecord(
            epoch=epoch,
            success_rate=float(success.mean()),
            env_steps=env_steps,
            updates=updates,
            wall_time=time.perf_counter() - start,
            train={key: float(np.mean(values)) for key, values in stats.items()},
        )
        records.append(record)
        if on_epoch is not None:
            on_epoch(record, tests)
    return records
