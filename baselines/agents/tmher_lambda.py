"""TMHER(lambda): MHER(lambda) on windows truncated where the goal is first reached (Sect. 5.2)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import (
    ValueFn,
    lambda_mixture,
    n_step_targets,
    truncated_length,
    window_length,
)
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config


@dataclass
class TMHERLambdaConfig(TD3Config):
    """n and lambda, with the values of MHER(lambda) (the ablation of Sect. D.2)."""

    n_steps: int = 3  # n; the study used 3, 5, 7 on robotics and 10 on the grid (Sect. D)
    lam: float = 0.7  # lambda of Eq. A13 (Sect. C.2)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "lam", 0, 1)


def tmher_lambda_target(batch: Batch, q_next: ValueFn, gamma: float, lam: float) -> torch.Tensor:
    """Eq. A13: y = sum_{j=1..n} lam^j y^^(j) / sum_{j=1..n} lam^j with truncated targets y^^(j).

    y^^(j) = y^(min(j, h)), where h cuts the window at the episode's end and after the first step
    whose reward is 0 (g reached): the rewards after it are dropped and the target bootstraps from
    the state where g was first reached.
    """
    n = batch.rewards.shape[1]
    h = truncated_length(batch.rewards, window_length(batch.steps_left, n))  # [B]
    values = q_next(batch.next_obs, batch.goal)  # [B, n], Q'(s_{t+j})
    y = n_step_targets(batch.rewards, values, gamma, h)  # [B, n], y^^(j)
    return lambda_mixture(y, lam)


class TMHERLambda(GoalTD3):
    name = "tmher-lambda"
    paper = "https://github.com/BR-MHER/BR-MHER"
    update_cost = (1.0, 0.3)
    Config = TMHERLambdaConfig

    def target(self, batch: Batch) -> torch.Tensor:
        return tmher_lambda_target(batch, self.bootstrap_value, self.gamma, self.config.lam)
