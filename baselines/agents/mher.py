"""MHER: goal-conditioned TD3 with the n-step hindsight target (Eq. A4)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import ValueFn, at_step, discounted_returns, window_length
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config


@dataclass
class MHERConfig(TD3Config):
    n_steps: int = 3  # n; the study used 3, 5, 7 on robotics and 10 on the grid (Sect. D)


def mher_target(batch: Batch, q_next: ValueFn, gamma: float) -> torch.Tensor:
    """Eq. A4: y^(h) = sum_{i<h} gamma^i r_i + gamma^h Q'(s_{t+h}), h = n' = min(n, T - t).

    Only s_{t+h} is bootstrapped, so Q' is evaluated once per transition.
    """
    n = batch.rewards.shape[1]
    h = window_length(batch.steps_left, n)  # [B]
    s_h = at_step(batch.next_obs, h)  # [B, obs_dim], s_{t+h}
    rewards = at_step(discounted_returns(batch.rewards, gamma), h)  # [B], sum_{i<h} gamma^i r_i
    return rewards + gamma**h * q_next(s_h, batch.goal)


class MHER(GoalTD3):
    name = "mher"
    paper = "https://arxiv.org/abs/2102.12962"
    update_cost = (1.0, 0.0)
    Config = MHERConfig

    def target(self, batch: Batch) -> torch.Tensor:
        return mher_target(batch, self.bootstrap_value, self.gamma)
