"""Pieces the multi-step targets share: window lengths, the 1..n-step targets, the lambda mixture.

Notation of the study (Eq. A4, A5, A13): for a transition s_t, a_t under goal g with an n-step
window, r_i = r(ag_{t+i+1}, g) and Q'(s) = min(Q1', Q2')(s, pi'(s, g), g); the j-step target is

    y^(j) = sum_{i<j} gamma^i r_i + gamma^j Q'(s_{t+j}),   j = 1..n.

Conventions, the same for every target built from these pieces:
- episode end: the window is cut at h = n' = min(n, T - t) steps, and y^(j) = y^(h) for j > h
  (the targets past the episode's end repeat the last one inside it). Episodes end by time limit,
  never by termination, so bootstrapping from the last state s_T is right.
- truncation (TMHER(lambda), BR-MHER): the window is further cut after the first step whose
  reward is 0, i.e. whose next state reaches the goal g; the rewards after it are dropped, y^(h)
  bootstraps from the state where g was first reached, and each y^(j), j > h, equals it.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

ValueFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]  # Q'(s, g) for [B, ...] states


def window_length(steps_left: torch.Tensor, n: int) -> torch.Tensor:
    """h = n' = min(n, T - t): the n-step window cut at the episode's end, [B]."""
    return steps_left.clamp(max=n)


def truncated_length(rewards: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
    """min(h, i* + 1) with i* the first window position whose reward is 0 (g reached), [B].

    rewards: [B, n], the -1/0 sparse rewards r_i. Zeros past the episode's end (the sampler's
    padding) lie beyond h and so never shorten the window.
    """
    not_yet_reached = (rewards != 0).long().cumprod(dim=1)  # [B, n], 1 before the first 0 reward
    first_reached = not_yet_reached.sum(dim=1)  # [B], i*, or n if g is never reached
    return torch.minimum(h, first_reached + 1)


def at_step(x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
    """x[:, h - 1]: the window's entry at step h, e.g. s_{t+h} from next_obs, [B, ...]."""
    index = (h - 1).view(-1, *([1] * (x.dim() - 1))).expand(-1, 1, *x.shape[2:])
    return x.gather(1, index).squeeze(1)


def discounted_returns(rewards: torch.Tensor, gamma: float) -> torch.Tensor:
    """sum_{i<j} gamma^i r_i for j = 1..n, [B, n]."""
    n = rewards.shape[1]
    discount = gamma ** torch.arange(n, dtype=rewards.dtype)  # [n], gamma^i
    return torch.cumsum(discount * rewards, dim=1)


def n_step_targets(
    rewards: torch.Tensor, values: torch.Tensor, gamma: float, h: torch.Tensor
) -> torch.Tensor:
    """y^(j) = sum_{i<j} gamma^i r_i + gamma^j Q'(s_{t+j}) for j = 1..n (Eq. A4), [B, n].

    rewards: [B, n] r_i; values: [B, n] Q'(s_{t+j}); h: [B] the window length, 1 <= h <= n.
    y^(j) = y^(h) for j > h: rewards and values past the cut never enter a target.
    """
    n = rewards.shape[1]
    j = torch.arange(1, n + 1)  # [n]
    y = discounted_returns(rewards, gamma) + gamma ** j.to(values.dtype) * values  # [B, n]
    return y.gather(1, torch.minimum(j, h[:, None]) - 1)  # [B, n], y^(min(j, h))


def lambda_mixture(y: torch.Tensor, lam: float) -> torch.Tensor:
    """sum_{j=1..n} lam^j y^(j) / sum_{j=1..n} lam^j (Eq. A5, A13), [B].

    The weights are written lam^(j-1), which differ from lam^j by a common factor lam that cancels;
    this way lam = 0 gives y^(1) exactly instead of 0 / 0.
    """
    n = y.shape[1]
    weights = lam ** torch.arange(n, dtype=y.dtype)  # [n], lam^(j-1)
    return (y * weights).sum(dim=1) / weights.sum()
