"""The asymmetric critic loss of QR-MHER and BR-MHER (Eq. 7 of the study, Algorithm 1)."""

from __future__ import annotations

import torch
from torch.nn import functional as F


def expectile_huber_loss(
    q: torch.Tensor, y: torch.Tensor, rho: float, kappa: float
) -> torch.Tensor:
    """mean over the batch of |rho - 1{u < 0}| * Huber_kappa(u), with the error u = y - Q.

    The form implemented is the expectile-Huber loss (the original code's "quantile" loss):
        Huber_kappa(u) = u^2 / 2                   if |u| <= kappa
                         kappa * (|u| - kappa / 2) otherwise,
    weighted by rho when the target is above the prediction (u > 0) and by 1 - rho when it is
    below. For |u| <= kappa it is rho-weighted squared error, whose minimiser is the rho-expectile
    of the target; it is not divided by kappa as QR-DQN's quantile Huber loss is. With rho = 0.5
    it is half the critic loss of the other agents (F.huber_loss with delta = kappa).

    It is half the original code's form, w * u^2 inside kappa and w * kappa * (2|u| - kappa)
    outside: the same minimiser, and Adam's steps are unchanged by a constant factor on the loss
    (up to its epsilon), so the factor is immaterial.
    """
    u = y - q  # [B]
    weight = torch.where(u < 0, 1.0 - rho, rho)  # [B]
    return (weight * F.huber_loss(q, y, delta=kappa, reduction="none")).mean()
