"""What the built-in learners share: generators, replay, normalizers, exploration, checkpoints.

GoalTD3 and WGCSL both learn an actor and a critic from hindsight-relabelled replay; this base
holds everything around their update rules, so each of them is only its networks and its step.
"""

from __future__ import annotations

import copy
from abc import abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from gcrl_bench.baselines.agent import ActMode, Agent, LearnerConfig
from gcrl_bench.baselines.buffer import EpisodeBuffer, Episodes
from gcrl_bench.baselines.exploration import Exploration
from gcrl_bench.baselines.networks import Actor
from gcrl_bench.baselines.normalizer import RunningNormalizer
from gcrl_bench.baselines.sampler import Batch, normalizer_goals, sample_windows
from gcrl_bench.envs import TaskSpec, make


class ReplayLearner(Agent):
    """An actor-critic agent over a replay of whole episodes. Subclasses call `build_networks`
    in their __init__ and implement `train_step`; `state_dict` covers `_MODULES`, the
    normalizers and the generators, and subclasses add their own counters to it."""

    _MODULES: ClassVar[tuple[str, ...]] = (
        "actor",
        "critic",
        "actor_target",
        "critic_target",
        "actor_optim",
        "critic_optim",
    )

    def __init__(self, spec: TaskSpec, config: LearnerConfig, seed: int):
        super().__init__(spec, config, seed)
        self.rng = np.random.default_rng(seed)
        # the goal statistics' draws have a generator of their own, leaving the batches' alone
        self.goal_stats_rng = np.random.default_rng([seed, 2])
        self.exploration = Exploration(spec, config.random_eps, config.noise_eps, self.rng)
        torch.manual_seed(seed)  # network initialisation
        self.gamma = spec.gamma
        self.reward_fn = make(spec).compute_reward
        self.obs_norm = RunningNormalizer(spec.obs_dim, **config.normalizer_settings())
        self.goal_norm = RunningNormalizer(spec.goal_dim, **config.normalizer_settings())
        self.buffer = EpisodeBuffer(
            spec.horizon, spec.obs_dim, spec.goal_dim, spec.action_dim, config.buffer_size
        )
        self.hidden = config.hidden_for(spec)
        self.in_size = spec.obs_dim + spec.goal_dim  # [obs, goal]

    def build_networks(
        self, make_critic: Callable[[], nn.Module], bounded_logits: bool = False
    ) -> None:
        """The actor, then the critic, their frozen target copies and their Adam optimizers."""
        spec, config = self.spec, self.config
        self.actor = Actor(
            self.in_size,
            spec.action_dim,
            self.hidden,
            config.hidden_layers,
            spec.discrete,
            bounded_logits=bounded_logits,
        )
        self.critic = make_critic()
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)

    @abstractmethod
    def train_step(self) -> dict[str, float]:
        """One gradient step on freshly sampled batches; returns its losses."""

    # -- inputs and replay ---------------------------------------------------------------------
    def inputs(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Normalized [obs, goal] for obs [B, ..., obs_dim]: a goal [B, goal_dim] is each
        sample's own, repeated over obs' other dims (a window's steps); a goal of obs' dims
        is taken as it is."""
        if 2 <= goal.dim() < obs.dim():  # [B, goal_dim] -> [B, 1, ..., goal_dim]
            goal = goal.view(goal.shape[0], *[1] * (obs.dim() - goal.dim()), goal.shape[-1])
        goal = goal.expand(*obs.shape[:-1], goal.shape[-1])
        return torch.cat([self.obs_norm(obs), self.goal_norm(goal)], dim=-1)

    def sample_batch(self, n_steps: int, relabel_prob: float) -> Batch:
        return sample_windows(
            self.buffer, self.config.batch_size, n_steps, relabel_prob, self.reward_fn, self.rng
        )

    def soft_update(self) -> None:
        tau = self.config.tau
        with torch.no_grad():
            for net, target in ((self.actor, self.actor_target), (self.critic, self.critic_target)):
                for p, p_target in zip(net.parameters(), target.parameters(), strict=True):
                    p_target.lerp_(p, tau)

    # -- the Agent interface -------------------------------------------------------------------
    def act(
        self, obs: np.ndarray, goal: np.ndarray, mode: ActMode
    ) -> tuple[np.ndarray, np.ndarray]:
        x = self.inputs(
            torch.as_tensor(obs, dtype=torch.float32), torch.as_tensor(goal, dtype=torch.float32)
        )
        return self.exploration.act(self.actor, x, mode)

    def store(self, episodes: Episodes) -> None:
        self.buffer.add(episodes)
        self.obs_norm.update(episodes.obs)
        self.goal_norm.update(
            normalizer_goals(episodes, self.config.relabel_prob, self.goal_stats_rng)
        )

    def train(self, batches: int) -> dict[str, float]:
        """Runs `batches` steps; each statistic is its mean over the steps that gave it (TD3's
        actor loss comes from every actor_delay-th step only)."""
        totals: dict[str, float] = {}
        counts: dict[str, int] = {}
        for _ in range(batches):
            for key, value in self.train_step().items():
                totals[key] = totals.get(key, 0.0) + value
                counts[key] = counts.get(key, 0) + 1
        return {key: totals[key] / counts[key] for key in totals}

    def behaviour_state(self) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "obs_norm": self.obs_norm.state_dict(),
            "goal_norm": self.goal_norm.state_dict(),
        }

    def load_behaviour_state(self, state: dict[str, Any], rng: np.random.Generator) -> None:
        self.actor.load_state_dict(state["actor"])
        self.obs_norm.load_state_dict(state["obs_norm"])
        self.goal_norm.load_state_dict(state["goal_norm"])
        self.exploration.rng = rng

    # -- checkpoints ---------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            **{name: getattr(self, name).state_dict() for name in self._MODULES},
            "obs_norm": self.obs_norm.state_dict(),
            "goal_norm": self.goal_norm.state_dict(),
            "rng": self.rng.bit_generator.state,
            "goal_stats_rng": self.goal_stats_rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),  # Gumbel-softmax draws use the global generator
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in self._MODULES:
            getattr(self, name).load_state_dict(state[name])
        self.obs_norm.load_state_dict(state["obs_norm"])
        self.goal_norm.load_state_dict(state["goal_norm"])
        self.rng.bit_generator.state = state["rng"]
        self.goal_stats_rng.bit_generator.state = state["goal_stats_rng"]
        torch.set_rng_state(state["torch_rng"])

    def buffer_state(self) -> dict[str, Any]:
        return self.buffer.state_dict()

    def load_buffer_state(self, state: dict[str, Any]) -> None:
        self.buffer.load_state_dict(state)
