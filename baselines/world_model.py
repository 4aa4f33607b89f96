"""MMHER's forward model of the environment (Table 2: 8 hidden layers of 256, L1 loss, Adam 1e-3).

The model predicts the normalized change of the observation,

    d = (s' - s) / sigma_s,

the step measured in units of the observations' running std sigma_s (the shared observation
normalizer's). This is the change of the normalized observation norm(s') - norm(s) of the original
MMHER code, written so that it inverts exactly, s' = s + sigma_s * d, even where the normalizer
clips. Its inputs are the normalized observation norm(s) and the action as the agent stores it
(already in [-1, 1], one-hot on discrete tasks, so it is not normalized again).
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from gcrl_bench.baselines.networks import mlp
from gcrl_bench.baselines.normalizer import RunningNormalizer


class WorldModel(nn.Module):
    """s_{t+1} = s_t + sigma_s * f(norm(s_t), a_t), with f an MLP trained by L1 on the delta d."""

    def __init__(
        self,
        obs_norm: RunningNormalizer,
        obs_dim: int,
        action_dim: int,
        hidden_size: int = 256,
        hidden_layers: int = 8,
    ):
        super().__init__()
        self.obs_norm = obs_norm  # shared with the agent, which updates it; not a parameter
        self.net = mlp(obs_dim + action_dim, hidden_size, hidden_layers, obs_dim)

    def normalized_delta(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """f(norm(s), a): the predicted (s' - s) / sigma_s, [..., obs_dim]."""
        return self.net(torch.cat([self.obs_norm(obs), action], dim=-1))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The predicted next observation s^' = s + sigma_s * f(norm(s), a), [..., obs_dim]."""
        return obs + self.obs_norm.std * self.normalized_delta(obs, action)

    def loss(self, obs: torch.Tensor, action: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """L1 between the predicted and the true normalized delta (s' - s) / sigma_s."""
        delta = (next_obs - obs) / self.obs_norm.std  # [B, obs_dim]
        return F.l1_loss(self.normalized_delta(obs, action), delta)
