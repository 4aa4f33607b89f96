"""Thread count of torch's CPU kernels, for runs that share the machine's cores."""

import torch


def set_torch_threads(count: int) -> None:
    torch.set_num_threads(max(1, count))


def torch_threads() -> int:
    """The thread count in force: results can differ in the last bits between thread counts."""
    return torch.get_num_threads()
