"""Replay of whole episodes of fixed horizon in preallocated arrays."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Episodes(NamedTuple):
    """A batch of E whole episodes of horizon T, as collected."""

    obs: np.ndarray  # [E, T+1, obs_dim]
    achieved_goals: np.ndarray  # [E, T+1, goal_dim]
    goal: np.ndarray  # [E, goal_dim], the desired goal, fixed within an episode
    actions: np.ndarray  # [E, T, action_dim]; discrete actions are stored one-hot
    log_mu: np.ndarray  # [E, T], log density of each action under the behaviour policy

    @property
    def count(self) -> int:
        return self.obs.shape[0]


class EpisodeBuffer:
    """A FIFO of whole episodes. Capacity is given in transitions, as in the study (1e6)."""

    def __init__(self, horizon: int, obs_dim: int, goal_dim: int, action_dim: int, capacity: int):
        if capacity < horizon:
            raise ValueError(
                f"a buffer of {capacity} transitions holds no whole episode of {horizon} steps; "
                f"give buffer_size >= {horizon}"
            )
        self.horizon = horizon
        self.max_episodes = capacity // horizon
        n = self.max_episodes
        self.obs = np.zeros((n, horizon + 1, obs_dim), np.float32)
        self.achieved_goals = np.zeros((n, horizon + 1, goal_dim), np.float32)
        self.goal = np.zeros((n, goal_dim), np.float32)
        self.actions = np.zeros((n, horizon, action_dim), np.float32)
        self.log_mu = np.zeros((n, horizon), np.float32)
        self.size = 0  # episodes stored
        self.next_index = 0  # where the next episode goes
        self.episodes_seen = 0

    @staticmethod
    def nbytes(horizon: int, obs_dim: int, goal_dim: int, action_dim: int, capacity: int) -> int:
        """The memory the arrays of a buffer of these sizes take, once filled."""
        per_episode = (horizon + 1) * (obs_dim + goal_dim) + goal_dim + horizon * (action_dim + 1)
        return 4 * per_episode * (capacity // horizon)  # float32

    @property
    def transitions(self) -> int:
        return self.size * self.horizon

    def add(self, episodes: Episodes) -> None:
        count = episodes.count
        if episodes.obs.shape[1] != self.horizon + 1:
            raise ValueError(
                f"episodes of horizon {episodes.obs.shape[1] - 1} given to a buffer of horizon "
                f"{self.horizon}"
            )
        index = (self.next_index + np.arange(count)) % self.max_episodes
        self.obs[index] = episodes.obs
        self.achieved_goals[index] = episodes.achieved_goals
        self.goal[index] = episodes.goal
        self.actions[index] = episodes.actions
        self.log_mu[index] = episodes.log_mu
        self.next_index = int((self.next_index + count) % self.max_episodes)
        self.size = min(self.size + count, self.max_episodes)
        self.episodes_seen += count

    def state_dict(self) -> dict[str, np.ndarray | int]:
        """The filled part of the buffer and its pointers, for checkpoints."""
        n = self.size
        return {
            **{key: getattr(self, key)[:n] for key in Episodes._fields},  # obs ... log_mu
            "size": n,
            "next_index": self.next_index,
            "episodes_seen": self.episodes_seen,
        }

    def load_state_dict(self, state: dict) -> None:
        n = int(state["size"])
        for key in Episodes._fields:
            getattr(self, key)[:n] = state[key]
        self.size, self.next_index = n, int(state["next_index"])
        self.episodes_seen = int(state["episodes_seen"])
