"""Sampling n-step windows with "future" hindsight relabelling, vectorized over the batch."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import torch

from gcrl_bench.baselines.buffer import EpisodeBuffer, Episodes

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (ag [..., d], g [..., d]) -> r [...]


class Batch(NamedTuple):
    """Transitions s_t, a_t with their n-step windows, under a (possibly relabelled) goal g.

    Window position i (0 <= i < n) holds r_i = r(ag_{t+i+1}, g), s_{t+i+1}, a_{t+i} and
    mu(a_{t+i}). Positions past the episode's end (i >= steps_left) hold reward 0 and repeat the
    last observation; every target cuts its window at n' = min(n, steps_left).
    Floats are float32, steps_left and goal_offset int64.
    """

    obs: torch.Tensor  # [B, obs_dim]           s_t
    action: torch.Tensor  # [B, action_dim]     a_t
    goal: torch.Tensor  # [B, goal_dim]         g, relabelled or not
    rewards: torch.Tensor  # [B, n]             r_i
    next_obs: torch.Tensor  # [B, n, obs_dim]   s_{t+i+1}
    actions: torch.Tensor  # [B, n, action_dim] a_{t+i}
    log_mu: torch.Tensor  # [B, n]              log mu(a_{t+i} | s_{t+i})
    steps_left: torch.Tensor  # [B]             T - t >= 1
    goal_offset: torch.Tensor  # [B]            t' - t when g = ag_{t'} (relabelled), else 0

    @property
    def is_relabelled(self) -> torch.Tensor:
        return self.goal_offset > 0


def later_steps(t: np.ndarray, horizon: int, rng: np.random.Generator) -> np.ndarray:
    """For each step t, a step t' drawn uniformly from {t+1, ..., T} ("future" relabelling)."""
    return t + 1 + (rng.random(t.shape) * (horizon - t)).astype(np.int64)


def normalizer_goals(
    episodes: Episodes, relabel_prob: float, rng: np.random.Generator
) -> np.ndarray:
    """The goals the goal normalizer learns from, as the study's code draws them: T per stored
    episode, each for a uniform step t, ag_{t'} of a uniform later step t' with probability
    `relabel_prob`, else the desired goal. So its statistics are those of the goals training
    sees, not of the achieved goals alone. [E * T, goal_dim]."""
    E, T = episodes.achieved_goals.shape[0], episodes.achieved_goals.shape[1] - 1
    episode = np.repeat(np.arange(E), T)  # [E*T]
    t = rng.integers(T, size=E * T)
    later = later_steps(t, T, rng)
    relabel = rng.random(E * T) < relabel_prob
    return np.where(
        relabel[:, None], episodes.achieved_goals[episode, later], episodes.goal[episode]
    )


def sample_windows(
    buffer: EpisodeBuffer,
    batch_size: int,
    n_steps: int,
    relabel_prob: float,
    reward_fn: RewardFn,
    rng: np.random.Generator,
) -> Batch:
    """Draws `batch_size` transitions uniformly from the buffer with their n-step windows.

    With probability `relabel_prob` the goal becomes the achieved goal ag_{t'} of a later step
    t' drawn uniformly from {t+1, ..., T} ("future" strategy). Rewards are recomputed with the
    task's vectorized reward function for the goal actually used. The draws and the rewards are
    numpy; the batch comes back as torch tensors (sharing the arrays' memory).
    """
    if buffer.size == 0:
        raise RuntimeError("cannot sample from an empty replay buffer")
    T = buffer.horizon
    episode = rng.integers(buffer.size, size=batch_size)  # [B]
    t = rng.integers(T, size=batch_size)  # [B]
    steps_left = T - t  # [B]

    relabel = rng.random(batch_size) < relabel_prob
    future_t = later_steps(t, T, rng)
    goal = np.where(
        relabel[:, None], buffer.achieved_goals[episode, future_t], buffer.goal[episode]
    )  # [B, goal_dim]

    i = np.arange(n_steps)  # window positions
    in_window = i[None, :] < steps_left[:, None]  # [B, n]
    step = np.minimum(t[:, None] + i[None, :], T - 1)  # [B, n], index of a_{t+i}, clamped
    next_achieved = buffer.achieved_goals[episode[:, None], step + 1]  # [B, n, goal_dim]
    rewards = reward_fn(next_achieved, goal[:, None, :]) * in_window  # [B, n]

    tensor = torch.as_tensor
    return Batch(
        obs=tensor(buffer.obs[episode, t]),
        action=tensor(buffer.actions[episode, t]),
        goal=tensor(goal.astype(np.float32)),
        rewards=tensor(rewards.astype(np.float32)),
        next_obs=tensor(buffer.obs[episode[:, None], step + 1]),
        actions=tensor(buffer.actions[episode[:, None], step]),
        log_mu=tensor(buffer.log_mu[episode[:, None], step]),
        steps_left=tensor(steps_left),
        goal_offset=tensor(np.where(relabel, future_t - t, 0)),
    )
