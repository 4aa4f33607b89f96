"""Fetch and Hand tasks: thin adapters over gymnasium-robotics."""

from __future__ import annotations

import gymnasium as gym


def make_robotics_env(env_id: str, **kwargs) -> gym.Env:
    """Builds a gymnasium-robotics goal env without gymnasium's wrappers.

    GoalTask enforces the horizon itself, so the TimeLimit, order and checker wrappers of
    `gym.make` would only add a Python call per step.
    """
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    return gym.make(env_id, disable_env_checker=True, **kwargs).unwrapped
