"""TensorBoard scalars of every epoch, written only where the tensorboard package is installed."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def tensorboard_installed() -> bool:
    return importlib.util.find_spec("tensorboard") is not None


class TensorBoardLog:
    """Writes each epoch record's numbers as scalars against env steps; does nothing otherwise."""

    def __init__(self, path: Path):
        self.writer = None
        if tensorboard_installed():
            from torch.utils.tensorboard import SummaryWriter  # optional: the tensorboard package

            self.writer = SummaryWriter(str(path))

    def write(self, record: dict) -> None:
        if self.writer is None:
            return
        for key, value in _numbers(record):
            self.writer.add_scalar(key, value, global_step=record["env_steps"])
        self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def _numbers(record: dict, prefix: str = ""):
    for key, value in record.items():
        if isinstance(value, dict):
            yield from _numbers(value, f"{prefix}{key}/")
        elif isinstance(value, (int, float)) and key not in ("epoch", "env_steps"):
            yield f"{prefix}{key}", value
