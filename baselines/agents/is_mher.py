"""IS-MHER: n-step hindsight targets corrected by Retrace(lambda) importance traces (Sect. A.7).

No public code of IS-MHER exists; this file defines it. With r_i = r(ag_{t+i+1}, g), the window
cut at h = n' = min(n, T - t), and Q' the target critics (min of the two), the target is

    y = sum_{i=1..h} gamma^(i-1) (prod_{k=1..i-1} c_k)
                     [ r_{i-1} + gamma Q'(s_{t+i}) - gamma c_i Q'(s_{t+i}, a_{t+i}) ],

    c_i = lam * min(1, pi(a_{t+i} | s_{t+i}) / mu(a_{t+i} | s_{t+i}))  for 1 <= i < h,  c_h = 0,

the target of Sect. A.7 with the c_i of Eq. A9 (its c_n = 0 is c_h = 0 here: the trace stops
where the window is cut at the episode's end). It equals Munos et al.'s sum of corrected TD
errors with Q' throughout,
    y = Q'(s_t, a_t) + sum_{i=0..h-1} gamma^i (prod_{k=1..i} c_k) delta_i,
    delta_i = r_i + gamma Q'(s_{t+i+1}) - Q'(s_{t+i}, a_{t+i}),
in which Q'(s_t, a_t) cancels, so it is never evaluated. The terms:
- Q'(s) = min(Q1', Q2')(s, pi'(s, g), g), the bootstrap every agent uses, stands for
  E_{a ~ pi}[Q'(s, a)]: the value at pi's mean action (continuous; pi's clipped noise is
  symmetric and zero-mean) or at its mode (discrete). It is not a sampled or summed expectation:
  so IS-MHER bootstraps exactly as HER and MHER do and differs from them only by its traces.
- Q'(s, a) = min(Q1', Q2')(s, a, g) at the stored action a.
- mu: the behaviour density recorded when the action was taken (ReplayLearner.act).
- pi, the target actor made stochastic (Sect. C.2):
  continuous: a = pi'(s, g) + clip(N(0, sigma^2), -c, c) per dimension, sigma = 0.2, c = 0.5
  (actions in [-1, 1]). Its density is prod_d N(a_d; pi'(s, g)_d, sigma^2) on the open box
  |a_d - pi'(s, g)_d| < c and 0 outside; the clip's atoms on the box's faces are never hit by
  a behaviour action. Like mu, it ignores the clamp of actions to [-1, 1].
  discrete: pi(a | s) = softmax of the target actor's logits (the main actor's Gumbel-softmax
  samples from the softmax of its logits).
With n = 1, or lam = 0, y is HER's target; with all c_i = 1 and Q'(s, a) = Q'(s), it is MHER's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch.nn import functional as F

from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import ValueFn, window_length
from gcrl_bench.baselines.td3 import GoalTD3, TD3Config

# (s [B, k, obs_dim], g [B, goal_dim], a [B, k, action_dim]) -> [B, k]
ActionFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@dataclass
class ISMHERConfig(TD3Config):
    n_steps: int = 3  # n; the study used 3, 5, 7 on robotics and 10 on the grid (Sect. D)
    lam: float = 0.7  # lambda of the traces c_i (Eq. A9, Sect. C.2)
    pi_noise: float = 0.2  # std of pi's Gaussian noise around pi'(s, g) (Sect. C.2)
    pi_noise_clip: float = 0.5  # pi's noise is clipped to +-this (Sect. C.2)
    CONTINUOUS_ONLY = (*TD3Config.CONTINUOUS_ONLY, "pi_noise", "pi_noise_clip")

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "lam", 0, 1)
        check_range(self, "pi_noise", 0, above=True)  # the density divides by it
        check_range(self, "pi_noise_clip", 0, above=True)


def is_mher_target(
    batch: Batch, q_next: ValueFn, q_taken: ActionFn, log_pi: ActionFn, gamma: float, lam: float
) -> torch.Tensor:
    """Retrace(lambda) (Sect. A.7, Eq. A9; written out in the module docstring), [B].

    q_next: Q'(s) for the states s_{t+1..t+n}; q_taken: Q'(s, a) and log_pi: log pi(a | s) for
    the stored actions a_{t+1..t+n-1} (a_{t+n} is outside the window; c_n = 0 makes it unneeded).
    """
    n = batch.rewards.shape[1]
    h = window_length(batch.steps_left, n)  # [B]
    s, a = batch.next_obs[:, : n - 1], batch.actions[:, 1:]  # s_{t+i}, a_{t+i}, i = 1..n-1
    i = torch.arange(1, n)  # [n-1]
    ratio = torch.exp(log_pi(s, batch.goal, a) - batch.log_mu[:, 1:])  # [B, n-1], pi / mu
    c = lam * ratio.clamp(max=1.0) * (i < h[:, None])  # [B, n-1], c_i, 0 from the cut on
    c_q = F.pad(c * q_taken(s, batch.goal, a), (0, 1))  # [B, n], c_i Q'(s_{t+i}, a_{t+i}), c_n = 0
    trace = torch.cumprod(F.pad(c, (1, 0), value=1.0), dim=1)  # [B, n], prod_{k<i} c_k
    discount = gamma ** torch.arange(n, dtype=c.dtype)  # [n], gamma^(i-1)
    q_s = q_next(batch.next_obs, batch.goal)  # [B, n], Q'(s_{t+i})
    return (discount * trace * (batch.rewards + gamma * q_s - gamma * c_q)).sum(dim=1)


def clipped_gaussian_log_prob(
    action: torch.Tensor, mean: torch.Tensor, std: float, clip: float
) -> torch.Tensor:
    """log density of mean + clip(N(0, std^2), -clip, clip) per dimension, summed, [...].

    Gaussian inside the open box |action - mean| < clip, -inf outside.
    """
    noise = action - mean
    log_gauss = -0.5 * (noise / std) ** 2 - math.log(std * math.sqrt(2 * math.pi))
    return torch.where(noise.abs() < clip, log_gauss, -math.inf).sum(-1)


class ISMHER(GoalTD3):
    name = "is-mher"
    paper = "https://arxiv.org/abs/1606.02647"
    update_cost = (1.0, 0.6)
    Config = ISMHERConfig

    def target(self, batch: Batch) -> torch.Tensor:
        return is_mher_target(
            batch,
            self.bootstrap_value,
            self.taken_value,
            self.target_log_prob,
            self.gamma,
            self.config.lam,
        )

    def taken_value(
        self, obs: torch.Tensor, goal: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        """Q'(s, a) = min(Q1', Q2')(s, a, g) for obs [B, k, obs_dim], action [B, k, action_dim]."""
        return self.critic_target.min_q(self.inputs(obs, goal), action)

    def target_log_prob(
        self, obs: torch.Tensor, goal: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        """log pi(a | s, g) of the stochastic target policy of the module docstring, [B, k]."""
        x = self.inputs(obs, goal)
        if self.spec.discrete:  # actions are stored one-hot
            return (torch.log_softmax(self.actor_target.logits(x), -1) * action).sum(-1)
        pi = self.actor_target(x)
        sigma, clip = self.config.pi_noise, self.config.pi_noise_clip
        return clipped_gaussian_log_prob(action, pi, sigma, clip)
