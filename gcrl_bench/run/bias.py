"""Off-policy bias metrics on deterministic test episodes (defined in docs/metrics.md)."""

from __future__ import annotations

import numpy as np


def shooting_bias(q: np.ndarray, rewards: np.ndarray, gamma: float) -> np.ndarray:
    """ISB = Q_0 - (sum_{t<L} gamma^t r_t + gamma^L Q_L), per episode.

    q: [E, L+1] values Q_t = min(Q1, Q2)(s_t, pi(s_t, g), g) along each episode; rewards: [E, L].
    """
    L = rewards.shape[1]
    discounts = gamma ** np.arange(L)
    return q[:, 0] - (rewards @ discounts + gamma**L * q[:, L])


def shifting_bias(q: np.ndarray, rewards: np.ndarray, gamma: float) -> np.ndarray:
    """TSB = Q_L - r_{L-1} / (1 - gamma): the final value against that of staying where it ended."""
    return q[:, -1] - rewards[:, -1] / (1.0 - gamma)


# the names bias_summary gives: each metric and its mean |.|, over all, successful, failed episodes
SUMMARY_KEYS = tuple(
    f"{metric}{absolute}{group}"
    for metric in ("isb", "tsb")
    for absolute in ("", "_abs")
    for group in ("", "_success", "_failure")
)


def bias_summary(
    q: np.ndarray, rewards: np.ndarray, success: np.ndarray, gamma: float
) -> dict[str, float | None]:
    """Mean and mean |.| of ISB and TSB over all, successful and failed episodes (None if none)."""
    metrics = {"isb": shooting_bias(q, rewards, gamma), "tsb": shifting_bias(q, rewards, gamma)}
    groups = {"": np.ones_like(success, bool), "_success": success > 0, "_failure": success <= 0}
    summary = {}
    for name, values in metrics.items():
        for suffix, mask in groups.items():
            chosen = values[mask]
            summary[f"{name}{suffix}"] = float(chosen.mean()) if chosen.size else None
            summary[f"{name}_abs{suffix}"] = float(np.abs(chosen).mean()) if chosen.size else None
    return summary
