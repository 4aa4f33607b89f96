"""BR-MHER: truncated MHER(lambda) targets and the asymmetric critic loss (Algorithm 1)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gcrl_bench.baselines.agents.tmher_lambda import tmher_lambda_target
from gcrl_bench.baselines.losses import expectile_huber_loss
from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config


@dataclass
class BRMHERConfig(TD3Config):
    """Algorithm 1: n, lambda (Eq. A13), rho and kappa (Eq. 7), the values of QR-MHER."""

    n_steps: int = 3  # n; the study used 3, 5, 7 on robotics and 10 on the grid (Sect. D)
    lam: float = 0.7  # lambda of Eq. A13 (Sect. C.2)
    rho: float = 0.75  # weight on positive errors y - Q > 0 (Eq. 7, Algorithm 1)
    kappa: float = 10.0  # Huber threshold of the asymmetric loss (Eq. 7, Algorithm 1)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "lam", 0, 1)
        check_range(self, "rho", 0, 1)
        check_range(self, "kappa", 0, above=True)


class BRMHER(GoalTD3):
    name = "br-mher"
    paper = "https://github.com/BR-MHER/BR-MHER"
    update_cost = (1.0, 0.3)
    Config = BRMHERConfig

    def target(self, batch: Batch) -> torch.Tensor:  # Algorithm 1, line 10
        return tmher_lambda_target(batch, self.bootstrap_value, self.gamma, self.config.lam)

    def critic_loss(self, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:  # line 11
        return expectile_huber_loss(q, y, self.config.rho, self.config.kappa)
