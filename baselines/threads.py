"""What of the CPU shapes torch's numbers: its thread count and its kernels' instruction set."""

import sys
from pathlib import Path

import torch


def set_torch_threads(count: int) -> None:
    torch.set_num_threads(max(1, count))


def torch_threads() -> int:
    """The thread count in force: results can differ in the last bits between thread counts."""
    return torch.get_num_threads()


def cpu() -> dict[str, str]:
    """The CPU's model and the instruction set torch's kernels use on it ("AVX2", "AVX512").
    Float results differ in their last bits between CPUs and training amplifies that, so a run
    replays to the bit only on a CPU like its own."""
    return {"model": _cpu_model(), "kernels": torch.backends.cpu.get_cpu_capability()}


def _cpu_model() -> str:
    if sys.platform.startswith("linux"):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                return value.strip()
    return "unknown"
