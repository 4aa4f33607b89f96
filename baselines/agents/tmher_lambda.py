"""TMHER(lambda): MHER(lambda) on windows truncated where the goal is first reached (Sect. 5.2)."""

from __future__ import annotations

import torch

from gcrl_bench.baselines.agents.mher_lambda import MHERLambdaConfig
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import (
    ValueFn,
    lambda_mixture,
    n_step_targets,
    truncated_length,
    window_length,
)  # fmt: skip
from gcrl_bench.baselines.td3 import GoalTD3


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
    Config = MHERLambdaConfig  # n and lambda, as MHER(lambda) (ablation of Sect. D.2)

    def target(self, batch: Batch) -> torch.Tensor:
        return tmher_lambda_target(batch, self.bootstrap_value, self.gamma, self.config.lam)
