"""The interface the harness drives. Every agent, built-in or plug-in, implements it."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.envs import TaskSpec

ActMode = Literal["random", "explore", "greedy"]


@dataclass
class AgentConfig:
    """Settings every agent has. Agents extend it with their own dataclass."""

    random_episodes: int = 100  # Table 1: random init episodes before learning


class Agent(ABC):
    """A goal-conditioned agent.

    The harness calls, in order: `act` to collect episodes (mode "random" for the first
    `config.random_episodes`, "explore" while training, "greedy" for test episodes), `store` with
    each batch of finished episodes, `train(batches)` once per cycle, and `q_value` on test
    episodes for the bias metrics. `state_dict`/`load_state_dict` checkpoint everything but the
    replay data, which `buffer_state`/`load_buffer_state` carry.
    """

    name: ClassVar[str]
    Config: ClassVar[type[AgentConfig]] = AgentConfig

    def __init__(self, spec: TaskSpec, config: AgentConfig, seed: int):
        self.spec, self.config, self.seed = spec, config, seed

    @abstractmethod
    def act(
        self, obs: np.ndarray, goal: np.ndarray, mode: ActMode
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions for E states: ([E, action_dim] float32, one-hot if discrete; [E] log mu(a|s))."""

    @abstractmethod
    def store(self, episodes: Episodes) -> None:
        """Adds finished episodes to the agent's replay (and its normalizer statistics)."""

    @abstractmethod
    def train(self, batches: int) -> dict[str, float]:
        """Runs `batches` gradient steps; returns mean losses and other statistics."""

    def q_value(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """min(Q1, Q2)(s, pi(s, g), g) for [..., obs_dim] states, or None without a Q function."""
        return None

    @abstractmethod
    def state_dict(self) -> dict[str, Any]: ...

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    def buffer_state(self) -> dict[str, Any]:
        return {}

    def load_buffer_state(self, state: dict[str, Any]) -> None:
        pass
