"""BR-MHER: truncated MHER(lambda) targets and the asymmetric critic loss (Algorithm 1)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gcrl_bench.baselines.agents.qr_mher import QRMHERConfig
from gcrl_bench.baselines.agents.tmher_lambda import tmher_lambda_target
from gcrl_bench.baselines.losses import expectile_huber_loss
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.td3 import GoalTD3


@dataclass
class BRMHERConfig(QRMHERConfig):
    """Algorithm 1: n, lambda (Eq. A13), rho and kappa (Eq. 7), the values of QR-MHER."""


class BRMHER(GoalTD3):
    name = "br-mher"
    Config = BRMHERConfig

    def target(self, batch: Batch) -> torch.Tensor:  # Algorithm 1, line 10
        return tmher_lambda_target(batch, self.bootstrap_value, self.gamma, self.config.lam)

    def critic_loss(self, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:  # line 11
        return expectile_huber_loss(q, y, self.config.rho, self.config.kappa)
