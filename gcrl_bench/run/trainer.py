"""The training loop: random episodes, then epochs of cycles (collect, store, train), then tests.

`Trainer` holds everything a run needs to stop after any epoch and resume exactly where it was:
the agent, its replay, the env copies' random generators and the counters.

Three options change how a run executes, never its budget (all are off in the study's protocol):
- overlap: while the agent trains on cycle k, a copy of it in another process collects cycle
  k + 1's episodes with the actor as it stood before cycle k's training, so those episodes come
  from an actor one cycle older than in the serial loop. Each epoch's first cycle is collected
  before it trains, so nothing is in flight at a checkpoint. Exploration draws from a generator of
  its own, so the numbers differ from a serial run's, but a run is deterministic per seed.
- precision "bf16": the agent's updates run under bf16 autocast (`update_precision`).
- compiled: the agent's MLPs run through torch.compile (`compile_networks`).
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from gcrl_bench.baselines.agent import Agent
from gcrl_bench.baselines.compiled import compile_networks
from gcrl_bench.baselines.precision import check_precision, update_precision
from gcrl_bench.envs import GoalTask, TaskSpec, make
from gcrl_bench.run.bias import bias_summary
from gcrl_bench.run.budgets import Budget
from gcrl_bench.run.collect import Rollout, collect
from gcrl_bench.run.overlap import Collector

TEST_ENV_COPIES = 12  # test episodes run 12 at a time


def copies_for_tests(test_episodes: int) -> int:
    return min(test_episodes, TEST_ENV_COPIES)


def played_test_episodes(test_episodes: int) -> int:
    """Test episodes run in whole rounds of the test env copies; the first `test_episodes` score."""
    copies = copies_for_tests(test_episodes)
    return math.ceil(test_episodes / copies) * copies


@dataclass
class EpochRecord:
    epoch: int  # 1-based
    success_rate: float  # fraction of deterministic test episodes successful at their last step
    env_steps: int  # training env steps so far, random episodes included
    updates: int  # gradient steps so far
    wall_time: float  # seconds of its epochs so far: episodes, updates, tests; resumes add up
    bias: dict[str, float] = field(default_factory=dict)  # ISB/TSB; empty without a Q function
    train: dict[str, float] = field(default_factory=dict)  # mean losses of the epoch's updates

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def seeded_envs(task: TaskSpec, count: int, seed: int) -> list[GoalTask]:
    return [make(task, seed=seed + i) for i in range(count)]


class Trainer:
    """Trains one agent on its task under a budget, one epoch at a time."""

    def __init__(
        self,
        agent: Agent,
        budget: Budget,
        seed: int,
        overlap: bool = False,
        precision: str = "fp32",
        compiled: bool = False,
    ):
        self.agent, self.budget, self.spec = agent, budget, agent.spec
        self.train_envs = seeded_envs(self.spec, budget.episodes_per_cycle, seed * 1000)
        copies = copies_for_tests(budget.test_episodes)
        self.test_envs = seeded_envs(self.spec, copies, seed * 1000 + 500)
        self.precision = check_precision(precision)
        if compiled:
            compile_networks(agent)
        self.collector = Collector(agent, len(self.train_envs)) if overlap else None
        # the collector's exploration generator: a stream of its own, kept here for checkpoints
        self.explore_rng = np.random.default_rng([seed, 1]).bit_generator.state
        self.epoch = 0
        self.env_steps = 0
        self.updates = 0
        self.wall_time = 0.0
        self.random_done = False
        # a chained hash of the states of every episode played: what the agent's actions did,
        # which `gcrl-bench check` compares where records can agree anyway (all failed, no losses)
        self.episodes_digest = ""

    def close(self) -> None:
        """Stops the collector process of an overlapping run."""
        if self.collector is not None:
            self.collector.close()

    def __enter__(self) -> Trainer:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def done(self) -> bool:
        return self.epoch >= self.budget.epochs

    def collect_random(self) -> None:
        """The random-action episodes that fill the replay before learning (Table 1)."""
        count = self.agent.config.random_episodes
        if self.budget.max_random_episodes is not None:
            count = min(count, self.budget.max_random_episodes)
        for _ in range(math.ceil(count / len(self.train_envs))):
            self._store(collect(self.train_envs, self.agent, "random"))
        if count == 0 and self.collector is not None:
            for env in self.train_envs:  # their first reset seeds them, before the collector
                env.reset()  # gets their generators (serially, the first episode resets them)
        self.random_done = True

    def run_epoch(self) -> EpochRecord:
        start = time.perf_counter()
        if not self.random_done:
            self.collect_random()
        losses: dict[str, list[float]] = {}
        cycles = self.budget.cycles(self.spec)
        for cycle in range(cycles):
            for key, value in self.run_cycle(more=cycle + 1 < cycles).items():
                losses.setdefault(key, []).append(value)
        success, bias = self.test()
        self.epoch += 1
        self.wall_time += time.perf_counter() - start
        return EpochRecord(
            epoch=self.epoch,
            success_rate=success,
            env_steps=self.env_steps,
            updates=self.updates,
            wall_time=self.wall_time,
            bias=bias,
            train={key: float(np.mean(values)) for key, values in losses.items()},
        )

    def run_cycle(self, more: bool) -> dict[str, float]:
        """One cycle: the cycle's exploring episodes go into the replay, then the agent trains.
        With overlap, the episodes are the collector's, and unless this is the epoch's last
        cycle (`more` False) the next cycle's are collected while the agent trains."""
        if self.collector is None:
            self._store(collect(self.train_envs, self.agent, "explore"))
        else:
            if not self.collector.pending:  # the epoch's first cycle waits for its episodes
                self._submit()
            rollout, env_rngs, self.explore_rng = self.collector.result()
            for env, state in zip(self.train_envs, env_rngs, strict=True):
                env.unwrapped.np_random.bit_generator.state = state
            self._store(rollout)
            if more:
                self._submit()
        with update_precision(self.precision):
            losses = self.agent.train(self.budget.batches_per_cycle)
        self.updates += self.budget.batches_per_cycle
        return losses

    def _submit(self) -> None:
        env_rngs = [env.unwrapped.np_random.bit_generator.state for env in self.train_envs]
        self.collector.submit(self.agent, env_rngs, self.explore_rng)

    def test(self) -> tuple[float, dict[str, float]]:
        """Greedy test episodes: the success rate and the bias metrics."""
        n = self.budget.test_episodes
        rounds = played_test_episodes(n) // len(self.test_envs)
        rollouts = [collect(self.test_envs, self.agent, "greedy") for _ in range(rounds)]
        obs = np.concatenate([r.episodes.obs for r in rollouts])[:n]  # [n, T+1, obs_dim]
        self._fingerprint(obs)
        goal = np.concatenate([r.episodes.goal for r in rollouts])[:n]  # [n, goal_dim]
        rewards = np.concatenate([r.rewards for r in rollouts])[:n]  # [n, T]
        success = np.concatenate([r.success for r in rollouts])[:n]  # [n]
        q = self.agent.q_value(obs, np.repeat(goal[:, None], obs.shape[1], axis=1))  # [n, T+1]
        bias = {} if q is None else bias_summary(q, rewards, success, self.spec.gamma)
        return float(success.mean()), bias

    def _store(self, rollout: Rollout) -> None:
        self.agent.store(rollout.episodes)
        self.env_steps += rollout.episodes.count * self.spec.horizon
        self._fingerprint(rollout.episodes.obs)

    def _fingerprint(self, obs: np.ndarray) -> None:
        states = np.ascontiguousarray(obs).tobytes()
        self.episodes_digest = hashlib.sha256(self.episodes_digest.encode() + states).hexdigest()

    # -- checkpoints -------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        envs = self.train_envs + self.test_envs
        return {
            "epoch": self.epoch,
            "env_steps": self.env_steps,
            "updates": self.updates,
            "wall_time": self.wall_time,
            "random_done": self.random_done,
            "episodes_digest": self.episodes_digest,
            "explore_rng": self.explore_rng,
            "env_rngs": [env.unwrapped.np_random.bit_generator.state for env in envs],
            "agent": self.agent.state_dict(),
            "buffer": self.agent.buffer_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.epoch, self.env_steps, self.updates = (
            state["epoch"],
            state["env_steps"],
            state["updates"],
        )
        self.wall_time, self.random_done = state["wall_time"], state["random_done"]
        self.explore_rng = state.get("explore_rng", self.explore_rng)  # older checkpoints lack it
        self.episodes_digest = state.get("episodes_digest", "")  # and this
        for env, rng_state in zip(self.train_envs + self.test_envs, state["env_rngs"], strict=True):
            env.reset()  # consumes the pending first-reset seed, then the generator is replaced
            env.unwrapped.np_random.bit_generator.state = rng_state
        self.agent.load_state_dict(state["agent"])
        self.agent.load_buffer_state(state["buffer"])
