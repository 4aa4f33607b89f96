"""The actor and twin critics of the shared learner (Table 1: 3 hidden layers, ReLU)."""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


class MLP(nn.Sequential):
    """Linear-ReLU hidden layers, then a linear output layer that runs in fp32 even under bf16
    autocast: Q-values, logits and predicted states keep full precision."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not torch.is_autocast_enabled(x.device.type):
            return super().forward(x)
        for layer in self[:-1]:
            x = layer(x)
        with torch.autocast(x.device.type, enabled=False):
            return self[-1](x.float())


def mlp(in_size: int, hidden_size: int, hidden_layers: int, out_size: int) -> MLP:
    layers: list[nn.Module] = []
    for _ in range(hidden_layers):
        layers += [nn.Linear(in_size, hidden_size), nn.ReLU(inplace=True)]  # no copy to keep
        in_size = hidden_size
    layers.append(nn.Linear(in_size, out_size))
    return MLP(*layers)


class Actor(nn.Module):
    """pi(s, g) on normalized inputs.

    Continuous: tanh, in [-1, 1] as every task's actions. Discrete: the output is a one-hot
    action; `hard_sample=True` draws it with the straight-through Gumbel-softmax (main actor,
    differentiable), otherwise it is the argmax (target actor, greedy acting). With
    `bounded_logits` (TD3's actor, as in the study's code) the logits are tanh'd into [-1, 1],
    so softmax(logits) keeps at least e^-2 times the top action's probability on every other
    action: the sampled policy keeps exploring, and an early wrong preference cannot grow into a
    near-deterministic one.
    """

    def __init__(
        self,
        in_size,
        action_dim,
        hidden_size,
        hidden_layers,
        discrete,
        bounded_logits=False,
    ):
        super().__init__()
        self.body = mlp(in_size, hidden_size, hidden_layers, action_dim)
        self.discrete, self.bounded_logits = discrete, bounded_logits

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        out = self.body(x)
        return torch.tanh(out) if self.bounded_logits else out

    def forward(self, x: torch.Tensor, hard_sample: bool = False) -> torch.Tensor:
        if not self.discrete:
            return torch.tanh(self.body(x))
        out = self.logits(x)
        if hard_sample:
            return F.gumbel_softmax(out, tau=1.0, hard=True)
        return F.one_hot(out.argmax(-1), out.shape[-1]).to(out.dtype)


class TwinCritic(nn.Module):
    """Q1(s, a, g) and Q2(s, a, g) on normalized [obs, goal] and the action scaled to [-1, 1]."""

    def __init__(self, in_size, action_dim, hidden_size, hidden_layers):
        super().__init__()
        self.q1 = mlp(in_size + action_dim, hidden_size, hidden_layers, 1)
        self.q2 = mlp(in_size + action_dim, hidden_size, hidden_layers, 1)

    def forward(self, x: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        xa = torch.cat([x, action], dim=-1)
        return self.q1(xa).squeeze(-1), self.q2(xa).squeeze(-1)

    def min_q(self, x: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        q1, q2 = self(x, action)
        return torch.minimum(q1, q2)
