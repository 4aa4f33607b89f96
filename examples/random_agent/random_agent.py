"""An example plug-in agent: a uniformly random policy. A baseline floor, not a learner.

It implements the Agent interface of gcrl_bench.baselines.agent and nothing more: every action is
drawn uniformly (a uniform one-hot on discrete tasks), whatever the mode, state or goal; it keeps no
replay, trains nothing and has no Q function, so its runs report success only (no ISB/TSB).

    gcrl-bench run --agent random_agent:RandomAgent --task quick --budget smoke   # from this folder
    pip install -e examples/random_agent && gcrl-bench run --agent random            # entry point
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gcrl_bench.baselines.agent import ActMode, Agent, AgentConfig
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.envs import TaskSpec

MAX_U = 1.0  # every task's continuous actions lie in [-1, 1]


@dataclass
class RandomConfig(AgentConfig):
    """Nothing to tune. random_episodes only changes how the first episodes are labelled."""


class RandomAgent(Agent):
    name = "random"
    Config = RandomConfig

    def __init__(self, spec: TaskSpec, config: RandomConfig, seed: int):
        super().__init__(spec, config, seed)
        self.rng = np.random.default_rng(seed)

    def act(
        self, obs: np.ndarray, goal: np.ndarray, mode: ActMode
    ) -> tuple[np.ndarray, np.ndarray]:
        count, d = obs.shape[0], self.spec.action_dim
        if self.spec.discrete:
            actions = np.eye(d, dtype=np.float32)[
                self.rng.integers(d, size=count)
            ]  # [E, d] one-hot
            log_mu = -np.log(d)
        else:
            actions = self.rng.uniform(-MAX_U, MAX_U, (count, d)).astype(np.float32)  # [E, d]
            log_mu = -d * np.log(2 * MAX_U)
        return actions, np.full(count, log_mu, np.float32)  # [E, d], [E]

    def store(self, episodes: Episodes) -> None:
        pass  # learns nothing, so keeps nothing

    def train(self, batches: int) -> dict[str, float]:
        return {}

    # q_value is inherited: None, so the harness records no bias metrics for this agent.

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
