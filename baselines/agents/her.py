"""HER: goal-conditioned TD3 with the one-step hindsight target (Eq. A1)."""

from __future__ import annotations

import torch

from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import ValueFn
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config


def her_target(batch: Batch, q_next: ValueFn, gamma: float) -> torch.Tensor:
    """Eq. A1: y = r_0 + gamma * Q'(s_{t+1}), with Q'(s) = min(Q1', Q2')(s, pi'(s, g), g)."""
    r_0, s_1 = batch.rewards[:, 0], batch.next_obs[:, 0]
    return r_0 + gamma * q_next(s_1, batch.goal)


class HER(GoalTD3):
    name = "her"
    paper = "https://arxiv.org/abs/1707.01495"
    update_cost = (1.0, 0.0)
    Config = TD3Config

    def target(self, batch: Batch) -> torch.Tensor:
        return her_target(batch, self.bootstrap_value, self.gamma)
