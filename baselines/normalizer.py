"""Running mean/std normalizer for observations and goals (numpy statistics, torch apply)."""

from __future__ import annotations

import numpy as np
import torch


class RunningNormalizer:
    """x -> clip((clip(x, -raw_clip, raw_clip) - mean) / std, -clip, clip).

    Statistics are accumulated in float64 over every vector seen; std is floored at eps.
    """

    def __init__(self, size: int, eps: float = 1e-4, clip: float = 5.0, raw_clip: float = 200.0):
        self.eps, self.clip, self.raw_clip = eps, clip, raw_clip
        self.sum = np.zeros(size)
        self.sum_sq = np.zeros(size)
        self.count = 0
        self.mean = torch.zeros(size)
        self.std = torch.ones(size)

    def update(self, x: np.ndarray) -> None:
        x = np.clip(x.reshape(-1, self.sum.size), -self.raw_clip, self.raw_clip).astype(np.float64)
        self.sum += x.sum(axis=0)
        self.sum_sq += np.square(x).sum(axis=0)
        self.count += x.shape[0]
        self._refresh()

    def _refresh(self) -> None:
        mean = self.sum / self.count
        var = np.maximum(self.eps**2, self.sum_sq / self.count - np.square(mean))
        self.mean = torch.as_tensor(mean, dtype=torch.float32)
        self.std = torch.as_tensor(np.sqrt(var), dtype=torch.float32)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        x = x.clamp(-self.raw_clip, self.raw_clip)
        return ((x - self.mean) / self.std).clamp(-self.clip, self.clip)

    def state_dict(self) -> dict:
        return {"sum": self.sum.copy(), "sum_sq": self.sum_sq.copy(), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.sum, self.sum_sq = np.array(state["sum"]), np.array(state["sum_sq"])
        self.count = int(state["count"])
        if self.count:
            self._refresh()
