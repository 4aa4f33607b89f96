"""Thread count of torch's CPU kernels, for runs that share the machine's cores."""

import torch


def set_torch_threads(count: int) -> None:
    torch.set_num_threads(max(1, count))
