"""Numeric precision of the learner's updates: fp32 (the study's) or bf16 autocast.

Torch is imported where it is used, so that the command line can read PRECISIONS cheaply.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

PRECISIONS = ("fp32", "bf16")


def check_precision(precision: str) -> str:
    if precision not in PRECISIONS:
        raise ValueError(f"precision {precision!r}: give one of {', '.join(PRECISIONS)}")
    return precision


def update_precision(precision: str) -> contextlib.AbstractContextManager:
    """The context the agent's updates run in. bf16: CPU autocast, so the networks' matrix
    products run in bf16 while parameters, gradients, optimizer state, targets and losses stay
    fp32 (every MLP's output layer runs in fp32 too, see `networks.MLP`)."""
    if check_precision(precision) == "fp32":
        return contextlib.nullcontext()
    return _bf16_autocast()


@contextlib.contextmanager
def _bf16_autocast():
    """Autocast with its cache of bf16 weight copies, emptied after every optimizer step: an
    update steps the critic and then reads it again for the actor's loss, which must see the
    stepped weights. (Target networks are not cached: their parameters need no gradient.)"""
    import torch
    from torch.optim.optimizer import register_optimizer_step_post_hook

    with torch.autocast("cpu", dtype=torch.bfloat16, cache_enabled=True):
        hook = register_optimizer_step_post_hook(lambda *_: torch.clear_autocast_cache())
        try:
            yield
        finally:
            hook.remove()


def cpu_has_bf16_units() -> bool:
    """Whether this CPU multiplies bf16 matrices in hardware (AVX512-BF16 or AMX). Without
    those, oneDNN emulates bf16 and it runs slower than fp32."""
    if not sys.platform.startswith("linux"):
        return False  # not probed: say so rather than guess
    flags = Path("/proc/cpuinfo").read_text().split()
    return "avx512_bf16" in flags or "amx_bf16" in flags
