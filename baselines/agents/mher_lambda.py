"""MHER(lambda): the lambda-weighted mixture of the 1..n-step hindsight targets (Eq. A5)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import ValueFn, lambda_mixture, n_step_targets, window_length
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config


@dataclass
class MHERLambdaConfig(TD3Config):
    n_steps: int = 3  # n; the study used 3, 5, 7 on robotics and 10 on the grid (Sect. D)
    lam: float = 0.7  # lambda of Eq. A5 (Sect. C.2)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "lam", 0, 1)


def mher_lambda_target(batch: Batch, q_next: ValueFn, gamma: float, lam: float) -> torch.Tensor:
    """Eq. A5: y = sum_{j=1..n} lam^j y^(j) / sum_{j=1..n} lam^j, y^(j) the j-step target (A4).

    The window is cut at the episode's end, h = n' = min(n, T - t), and y^(j) = y^(h) for j > h.
    """
    n = batch.rewards.shape[1]
    h = window_length(batch.steps_left, n)  # [B]
    values = q_next(batch.next_obs, batch.goal)  # [B, n], Q'(s_{t+j})
    y = n_step_targets(batch.rewards, values, gamma, h)  # [B, n], y^(j)
    return lambda_mixture(y, lam)


class MHERLambda(GoalTD3):
    name = "mher-lambda"
    paper = "https://arxiv.org/abs/2102.12962"
    update_cost = (1.0, 0.3)
    Config = MHERLambdaConfig

    def target(self, batch: Batch) -> torch.Tensor:
        return mher_lambda_target(batch, self.bootstrap_value, self.gamma, self.config.lam)
