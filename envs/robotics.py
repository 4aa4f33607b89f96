"""Fetch and Hand tasks: thin adapters over gymnasium-robotics."""

from __future__ import annotations

import contextlib
import io
import sys

import gymnasium as gym

# gymnasium-robotics 1.4.2 prints this notice on import; it is about Adroit envs, which the
# suite does not use, and would otherwise head every run's output (once per worker).
_ADROIT_NOTICE = "AdroitHandRelocateDense-v1, AdroitHandHammerDense-v1, AdroitHandDoorDense-v1"


def _import_gymnasium_robotics():
    """Imports gymnasium_robotics, passing on everything it prints but the Adroit notice."""
    printed = io.StringIO()
    try:
        with contextlib.redirect_stderr(printed):
            import gymnasium_robotics
    finally:  # what a failing import printed matters most
        for line in printed.getvalue().splitlines(keepends=True):
            if not line.startswith(_ADROIT_NOTICE):
                sys.stderr.write(line)
    return gymnasium_robotics


def make_robotics_env(env_id: str, **kwargs) -> gym.Env:
    """Builds a gymnasium-robotics goal env without gymnasium's wrappers.

    GoalTask enforces the horizon itself, so the TimeLimit, order and checker wrappers of
    `gym.make` would only add a Python call per step.
    """
    gym.register_envs(_import_gymnasium_robotics())
    return gym.make(env_id, disable_env_checker=True, **kwargs).unwrapped
