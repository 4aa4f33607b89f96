"""The interface the harness drives. Every agent, built-in or plug-in, implements it."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np

from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.baselines.ranges import check_flag, check_range
from gcrl_bench.envs import TaskSpec

ActMode = Literal["random", "explore", "greedy"]
ConfigT = TypeVar("ConfigT", bound="AgentConfig")


@dataclass
class AgentConfig:
    """Settings every agent has. Agents extend it with their own dataclass; each class checks the
    fields it declares in `__post_init__` (calling its parent's first), with `check_range`."""

    random_episodes: int = 100  # Table 1: random init episodes before learning
    # settings that act on continuous actions only: on a discrete task they keep their defaults
    CONTINUOUS_ONLY: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        check_range(self, "random_episodes", 0, integer=True)

    def for_task(self: ConfigT, spec: TaskSpec) -> ConfigT:
        """The config as it runs on `spec`: settings whose value depends on the task are filled in.

        The harness runs and records what this returns. As it is by default: no setting depends
        on the task.
        """
        return self


@dataclass
class LearnerConfig(AgentConfig):
    """The settings of Table 1 that every built-in learner shares, with the study's values."""

    hidden_size: int | None = None  # None: 256 on robotics tasks, 512 on the grid
    hidden_layers: int = 3
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    batch_size: int = 1024
    buffer_size: int = 1_000_000  # transitions
    tau: float = 0.005  # soft target update, polyak 0.995
    random_eps: float = 0.3  # epsilon-greedy exploration
    noise_eps: float = 0.2  # Gaussian action noise std, actions in [-1, 1] (continuous only)
    relabel_prob: float = 0.8  # "future" relabelling probability p_h
    clip_target: bool = True  # clip targets to the range of returns
    norm_eps: float = 1e-4
    norm_clip: float = 5.0
    obs_clip: float = 200.0
    CONTINUOUS_ONLY: ClassVar[tuple[str, ...]] = ("noise_eps",)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "hidden_size", 1, integer=True, none="256 robotics, 512 grid")
        check_range(self, "hidden_layers", 0, integer=True)
        for name in ("actor_lr", "critic_lr", "noise_eps"):
            check_range(self, name, 0, above=True)
        for name in ("norm_eps", "norm_clip", "obs_clip"):  # 1e6 already disables a clip
            check_range(self, name, 0, 1e6, above=True)
        check_range(self, "batch_size", 1, integer=True)
        check_range(self, "buffer_size", 1, integer=True)
        for name in ("tau", "random_eps", "relabel_prob"):
            check_range(self, name, 0, 1)
        check_flag(self, "clip_target")

    def hidden_for(self, spec: TaskSpec) -> int:
        return self.hidden_size or (512 if spec.discrete else 256)

    def normalizer_settings(self) -> dict[str, float]:
        return {"eps": self.norm_eps, "clip": self.norm_clip, "raw_clip": self.obs_clip}


class Agent(ABC):
    """A goal-conditioned agent.

    The harness calls, in order: `act` to collect episodes (mode "random" for the first
    `config.random_episodes`, "explore" while training, "greedy" for test episodes), `store` with
    each batch of finished episodes, `train(batches)` once per cycle, and `q_value` on test
    episodes for the bias metrics. `state_dict`/`load_state_dict` checkpoint everything but the
    replay data, which `buffer_state`/`load_buffer_state` carry. `behaviour_state` is optional:
    it lets a copy of the agent collect in another process while the agent trains.
    """

    name: ClassVar[str]
    Config: ClassVar[type[AgentConfig]] = AgentConfig
    paper: ClassVar[str] = ""  # where the agent is defined: the link of its board entries
    # one gradient step against HER's, as base + per_step * (n - 1), for the planner's estimate:
    # the lambda targets bootstrap at every state of the window, IS-MHER also at the stored
    # actions, MMHER adds its world model (benchmarks/target_cost.py measures them)
    update_cost: ClassVar[tuple[float, float]] = (1.0, 0.25)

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

    def behaviour_state(self) -> dict[str, Any] | None:
        """What `act` reads (for the built-ins: the actor and its input normalizers), sent each
        cycle to a copy of the agent that collects episodes in another process (`--overlap`).
        None, the default: the agent cannot act through a copy."""
        return None

    def load_behaviour_state(self, state: dict[str, Any], rng: np.random.Generator) -> None:
        """Makes this copy act as the agent whose `behaviour_state` it got, drawing its
        exploration from `rng`."""
        raise NotImplementedError(f"{type(self).__name__} defines no behaviour_state")

    @abstractmethod
    def state_dict(self) -> dict[str, Any]: ...

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    def buffer_state(self) -> dict[str, Any]:
        """The replay, checkpointed apart from `state_dict`; agents without one keep {}."""
        return {}

    def load_buffer_state(self, state: dict[str, Any]) -> None:  # noqa: B027 (optional hook)
        """Restores `buffer_state`; nothing to restore by default."""
