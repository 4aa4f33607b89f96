"""--compile: the agent's MLPs run through torch.compile (TorchInductor).

Inductor fuses each layer's bias, ReLU and precision casts, forward and backward, into fewer
passes over memory; the matrix products stay oneDNN's. Off by default: the first cycles wait
for the compiler (tens of seconds), it needs a C++ compiler, and the numbers differ from the
eager ones in their last bits (a compiled run is still deterministic per seed and machine).
Torch is imported where it is used, so that the command line can check for a compiler cheaply.
"""

from __future__ import annotations

import os
import shutil

# one code object, MLP.forward, serves every network, batch shape and grad mode of a run
RECOMPILE_LIMIT = 64


def compiler_missing() -> str | None:
    """Why --compile cannot run on this machine, or None when it can."""
    compiler = os.environ.get("CXX", "g++")
    if shutil.which(compiler) is None:
        return (
            f"--compile needs a C++ compiler for TorchInductor, and {compiler} is not on PATH: "
            "install g++, or name another compiler in CXX"
        )
    return None


def compile_networks(agent: object) -> int:
    """Compiles every MLP of the agent's networks in place, so that their parameters and
    state_dict keys stay as they are; returns how many it compiled."""
    import torch
    from torch import nn

    from gcrl_bench.baselines.networks import MLP

    torch._dynamo.config.recompile_limit = max(
        torch._dynamo.config.recompile_limit, RECOMPILE_LIMIT
    )
    networks = [value for value in vars(agent).values() if isinstance(value, nn.Module)]
    mlps = {id(m): m for network in networks for m in network.modules() if isinstance(m, MLP)}
    for mlp in mlps.values():
        mlp.compile()
    return len(mlps)
