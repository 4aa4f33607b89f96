"""Goal-conditioned TD3 over hindsight-relabelled episodes: the learner all agents but WGCSL share.

An agent is this learner plus its critic target (`target`) and, for QR/BR, its critic loss
(`critic_loss`); MMHER adds its learned model. Everything else, from exploration to the delayed
actor update, is common.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F

from gcrl_bench.baselines.agent import LearnerConfig
from gcrl_bench.baselines.learner import ReplayLearner
from gcrl_bench.baselines.networks import TwinCritic
from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.envs import TaskSpec


@dataclass
class TD3Config(LearnerConfig):
    """Table 1 of the study: the shared settings and TD3's own; the defaults are its values."""

    actor_delay: int = 2  # actor and target updates every k critic steps
    action_l2: float = 1.0  # quadratic penalty on actions
    huber_delta: float = 10.0  # critic loss; squared error at these reward scales
    target_noise: float = 0.0  # TD3 target policy smoothing, off as in the study
    target_noise_clip: float = 0.5
    n_steps: int = 1  # window length the sampler draws; multi-step agents raise it
    CONTINUOUS_ONLY = (*LearnerConfig.CONTINUOUS_ONLY, "target_noise", "target_noise_clip")

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "actor_delay", 1, integer=True)
        check_range(self, "huber_delta", 0, above=True)
        for name in ("action_l2", "target_noise", "target_noise_clip"):
            check_range(self, name, 0)
        check_range(self, "n_steps", 1, integer=True)


class GoalTD3(ReplayLearner):
    """TD3 with twin critics, clipped double Q, delayed actor and target updates, and HER replay.

    Subclasses define `target(batch) -> y` (under no_grad, before clipping) and may override
    `critic_loss(q, y)`. Targets get Q'(s) = min(Q1', Q2')(s, pi'(s, g), g) from
    `bootstrap_value`.
    """

    Config = TD3Config

    def __init__(self, spec: TaskSpec, config: TD3Config, seed: int):
        super().__init__(spec, config, seed)
        self.torch_generator = torch.Generator().manual_seed(seed)  # target policy smoothing
        self.build_networks(
            lambda: TwinCritic(self.in_size, spec.action_dim, self.hidden, config.hidden_layers),
            bounded_logits=True,  # the Gumbel-softmax actor on discrete tasks
        )
        self.critic_updates = 0

    # -- the pluggable pieces ----------------------------------------------------------------------
    @abstractmethod
    def target(self, batch: Batch) -> torch.Tensor:
        """The critic target y for each transition of the batch, [B]."""

    @torch.no_grad()
    def clipped_target(self, batch: Batch) -> torch.Tensor:
        """The target, clipped to the range of returns [-1 / (1 - gamma), 0] of -1/0 rewards."""
        y = self.target(batch)
        if self.config.clip_target:
            y = y.clamp(-1.0 / (1.0 - self.gamma), 0.0)
        return y

    def critic_loss(self, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return F.huber_loss(q, y, delta=self.config.huber_delta)

    # -- values ------------------------------------------------------------------------------------
    def target_action(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """pi'(s, g), with TD3's clipped smoothing noise when `target_noise` > 0."""
        action = self.actor_target(self.inputs(obs, goal))
        if self.config.target_noise > 0 and not self.spec.discrete:
            noise = torch.randn(action.shape, generator=self.torch_generator)
            noise = (noise * self.config.target_noise).clamp(
                -self.config.target_noise_clip, self.config.target_noise_clip
            )
            action = (action + noise).clamp(-1.0, 1.0)
        return action

    def bootstrap_value(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Q'(s) = min(Q1', Q2')(s, pi'(s, g), g) for obs [B, ..., obs_dim], goal [B, goal_dim]."""
        x = self.inputs(obs, goal)
        return self.critic_target.min_q(x, self.target_action(obs, goal))

    # -- training ----------------------------------------------------------------------------
    def sample(self) -> Batch:
        return self.sample_batch(self.config.n_steps, self.config.relabel_prob)

    def train_step(self) -> dict[str, float]:
        return self.update(self.sample())

    def update(self, batch: Batch) -> dict[str, float]:
        """One critic step; every `actor_delay` steps also an actor step and the target update."""
        y = self.clipped_target(batch)
        x = self.inputs(batch.obs, batch.goal)
        q1, q2 = self.critic(x, batch.action)
        critic_loss = self.critic_loss(q1, y) + self.critic_loss(q2, y)
        self.critic_optim.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optim.step()
        self.critic_updates += 1
        stats = {
            "critic_loss": critic_loss.item(),
            "q": q1.mean().item(),
            "target": y.mean().item(),
        }

        if self.critic_updates % self.config.actor_delay == 0:
            pi = self.actor(x, hard_sample=True)
            actor_loss = -self.critic.q1(torch.cat([x, pi], -1)).mean()
            # on a straight-through one-hot sample the penalty's gradient lowers the sampled
            # action's probability, which keeps the Gumbel-softmax logits from saturating
            actor_loss = actor_loss + self.config.action_l2 * pi.pow(2).mean()
            self.actor_optim.zero_grad(set_to_none=True)
            # the actor's gradient only: the critic's weight gradients would be computed for
            # nothing, as the critic's next step starts from zero_grad
            actor_loss.backward(inputs=list(self.actor.parameters()))
            self.actor_optim.step()
            self.soft_update()
            stats["actor_loss"] = actor_loss.item()
        return stats

    def q_value(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            x = self.inputs(
                torch.as_tensor(obs, dtype=torch.float32),
                torch.as_tensor(goal, dtype=torch.float32),
            )
            return self.critic.min_q(x, self.actor(x)).numpy()

    # -- checkpoints ---------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "critic_updates": self.critic_updates,
            "torch_generator": self.torch_generator.get_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.critic_updates = int(state["critic_updates"])
        self.torch_generator.set_state(state["torch_generator"])
