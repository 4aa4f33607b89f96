"""MMHER: HER's one-step target mixed with an n-step one imagined by a learned model (Eq. A6, A7).

From the real next state s_{t+1} the target actor pi' pursues the goal g for n - 1 steps through
the world model M; the imagined states are rewarded with the task's reward on their achieved goals
phi(s) (TaskSpec.obs_to_goal), and Q' bootstraps at the last of them.

The imagined path is not cut at the episode's end: episodes end by time limit, never by
termination, so the critic values s_T as if the episode went on, and the model goes on the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch

from gcrl_bench.baselines.agents.her import her_target
from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch, RewardFn, sample_windows
from gcrl_bench.baselines.targets import ValueFn
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config
from gcrl_bench.baselines.world_model import WorldModel
from gcrl_bench.envs import TaskSpec

Dynamics = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]  # M(s, a) -> s', [B, obs_dim]
PolicyFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]  # pi'(s, g) -> a, [B, action_dim]
ObsRewardFn = Callable[
    [torch.Tensor, torch.Tensor], torch.Tensor
]  # r(phi(s), g): [B, k, obs_dim] -> [B, k]


def observation_reward(obs_to_goal: Callable[[Any], Any], reward_fn: RewardFn) -> ObsRewardFn:
    """r(phi(s), g) on torch observations: the task's (numpy) reward on the mapped achieved goals.

    obs_to_goal slices the last axis, so it maps torch tensors as it maps arrays; the reward
    function is numpy, so the achieved goals go through numpy once per target, for all k steps.
    """

    def reward(obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        achieved = obs_to_goal(obs).numpy()  # [B, k, goal_dim]
        return torch.as_tensor(reward_fn(achieved, goal[:, None].numpy()))  # [B, k]

    return reward


def imagined_return(
    batch: Batch,
    model: Dynamics,
    policy: PolicyFn,
    q_next: ValueFn,
    reward: ObsRewardFn,
    gamma: float,
    n: int,
) -> torch.Tensor:
    """Eq. A6: y_M = r_0 + sum_{i=1..n-1} gamma^i r(phi(s^_i), g) + gamma^n Q'(s^_{n-1}), [B].

    s^_0 = s_{t+1} is real; s^_i = M(s^_{i-1}, pi'(s^_{i-1}, g)) is the i-th imagined state,
    standing for s_{t+1+i}. With n = 1 nothing is imagined and y_M is HER's target.
    """
    r_0, s, g = (
        batch.rewards[:, 0],
        batch.next_obs[:, 0],
        batch.goal,
    )  # [B], [B, obs_dim], [B, goal_dim]
    imagined = []
    for _ in range(n - 1):
        s = model(s, policy(s, g))  # s^_i, [B, obs_dim]
        imagined.append(s)
    y_M = r_0 + gamma**n * q_next(s, g)
    if imagined:
        r = reward(torch.stack(imagined, dim=1), g)  # [B, n-1], r(phi(s^_i), g) for i = 1..n-1
        discount = gamma ** torch.arange(1, n, dtype=r.dtype)  # [n-1], gamma^i
        y_M = y_M + (discount * r).sum(dim=1)
    return y_M


def mmher_target(
    batch: Batch,
    model: Dynamics,
    policy: PolicyFn,
    q_next: ValueFn,
    reward: ObsRewardFn,
    gamma: float,
    n: int,
    alpha: float,
) -> torch.Tensor:
    """Eq. A7: y = (alpha * y_M + y^(1)) / (1 + alpha), with y^(1) HER's one-step target, [B]."""
    y_M = imagined_return(batch, model, policy, q_next, reward, gamma, n)
    return (alpha * y_M + her_target(batch, q_next, gamma)) / (1 + alpha)


@dataclass
class MMHERConfig(TD3Config):
    """Table 1, with MMHER's world model from Table 2 and alpha from Sect. C.2."""

    random_episodes: int = 500  # Table 1: 500 random init episodes for MMHER
    n_steps: int = 3  # n: the model rolls n - 1 steps (the study: 3, 5, 7 robotics, 10 grid)
    alpha: float = 0.5  # Eq. A7: weight of the model-based target (Sect. C.2)
    model_hidden_size: int = 256  # Table 2
    model_hidden_layers: int = 8  # Table 2
    model_lr: float = 1e-3  # Table 2, Adam
    model_batch_size: int = 512  # Table 2
    model_warmup: int = 500  # Table 2: model updates once the random episodes are stored
    model_updates_per_batch: int = 1  # model updates per agent update (the public code's: 2)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "alpha", 0)
        check_range(self, "model_hidden_size", 1, integer=True)
        check_range(self, "model_hidden_layers", 0, integer=True)
        check_range(self, "model_lr", 0, above=True)
        check_range(self, "model_batch_size", 1, integer=True)
        check_range(self, "model_warmup", 0, integer=True)
        check_range(self, "model_updates_per_batch", 0, integer=True)


class MMHER(GoalTD3):
    name = "mmher"
    paper = "https://arxiv.org/abs/2102.12962"
    update_cost = (1.0, 0.6)
    Config = MMHERConfig
    _MODULES = GoalTD3._MODULES + ("model", "model_optim")

    def __init__(self, spec: TaskSpec, config: MMHERConfig, seed: int):
        super().__init__(spec, config, seed)
        self.model = WorldModel(
            self.obs_norm,
            spec.obs_dim,
            spec.action_dim,
            config.model_hidden_size,
            config.model_hidden_layers,
        )
        self.model_optim = torch.optim.Adam(self.model.parameters(), lr=config.model_lr)
        self.model_updates = 0
        self.imagined_reward = observation_reward(spec.obs_to_goal, self.reward_fn)

    def target(self, batch: Batch) -> torch.Tensor:
        return mmher_target(
            batch,
            self.model,
            self.target_action,
            self.bootstrap_value,
            self.imagined_reward,
            self.gamma,
            self.config.n_steps,
            self.config.alpha,
        )

    def train(self, batches: int) -> dict[str, float]:
        if self.model_updates == 0:  # the first call comes once the random episodes are stored
            self.train_model(self.config.model_warmup)
        return super().train(batches)

    def update(self, batch: Batch) -> dict[str, float]:
        model_loss = self.train_model(self.config.model_updates_per_batch)
        stats = super().update(batch)
        return stats if model_loss is None else {**stats, "model_loss": model_loss}

    def train_model(self, steps: int) -> float | None:
        """`steps` L1 updates of the model on uniform replay transitions; returns the last loss
        (None for no step)."""
        last = None
        for _ in range(steps):
            batch = sample_windows(
                self.buffer, self.config.model_batch_size, 1, 0.0, self.reward_fn, self.rng
            )
            loss = self.model.loss(batch.obs, batch.action, batch.next_obs[:, 0])
            self.model_optim.zero_grad(set_to_none=True)
            loss.backward()
            self.model_optim.step()
            last = loss.item()
        self.model_updates += steps
        return last

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "model_updates": self.model_updates}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.model_updates = int(state["model_updates"])
