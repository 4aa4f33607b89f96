"""The bf16 mode's numerics at fp32 speed, for CPUs without bf16 matrix units, and a check of
how close they come to torch's own bf16 kernels.

    python benchmarks/bf16_numerics.py --task FetchPush

Without AVX512-BF16 or AMX, torch multiplies bf16 matrices in software, 10 to 20 times slower
than fp32: a 20-epoch FetchPush run under `--precision bf16` takes over six hours on such a CPU.
`Bf16MatmulInFp32` does every bf16 matrix product the way bf16 hardware does it. The product
of two bf16 numbers is exact in fp32, so it multiplies the bf16 operands in fp32, accumulates
in fp32 and rounds the result to bf16. Everything else is the bf16 mode itself: autocast and
its casts, the bf16 activations and gradients, the fp32 output layers. Only the kernel that
does the arithmetic is swapped, so the results differ from torch's bf16 kernels only where the
two sum in another order and a result lands on the other side of a bf16 rounding boundary.
`modes_learning.py` trains with it in its modes "serial bf16 simulated" and "overlap bf16
simulated".

This script trains the agent a few cycles in fp32, then takes one update (critic and actor) from
that state three ways: in fp32, in the bf16 mode with torch's kernels, and in the bf16 mode with
the simulated ones. For each network's gradients it prints how far the simulation lands from
torch's bf16 kernels, next to how far fp32 lands from them.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import time

import torch
from torch.optim.optimizer import register_optimizer_step_pre_hook
from torch.utils._python_dispatch import TorchDispatchMode

from gcrl_bench.baselines.precision import cpu_has_bf16_units, update_precision
from gcrl_bench.baselines.threads import set_torch_threads
from gcrl_bench.envs import task_spec
from gcrl_bench.run.budgets import get_budget, with_settings
from gcrl_bench.run.plugins import agent_class, build_config
from gcrl_bench.run.trainer import Trainer

aten = torch.ops.aten
MATMULS = (aten.mm.default, aten.addmm.default, aten.bmm.default, aten.baddbmm.default)


class Bf16MatmulInFp32(TorchDispatchMode):
    """Every matrix product of bf16 tensors computed in fp32 on the same bf16 values and rounded
    to bf16. It sits below autocast and autograd, so it sees the forward and backward products
    with the dtypes autocast gave them; every other op runs unchanged."""

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in MATMULS and any(_is_bf16(arg) for arg in args):
            fp32 = [arg.float() if _is_bf16(arg) else arg for arg in args]
            return func(*fp32, **kwargs).bfloat16()
        return func(*args, **kwargs)


def _is_bf16(value) -> bool:
    return isinstance(value, torch.Tensor) and value.dtype == torch.bfloat16


def simulated(enabled: bool) -> contextlib.AbstractContextManager:
    return Bf16MatmulInFp32() if enabled else contextlib.nullcontext()


def one_update(agent, state: dict, batch, precision: str, simulate: bool) -> dict[str, list]:
    """The gradients of each optimizer step of one critic-and-actor update from `state`."""
    agent.load_state_dict(copy.deepcopy(state))
    agent.critic_updates = agent.config.actor_delay - 1  # this update steps the actor too
    grads = {}
    names = {id(agent.critic_optim): "critic", id(agent.actor_optim): "actor"}

    def keep(optimizer, *_):
        params = [p for group in optimizer.param_groups for p in group["params"]]
        grads[names[id(optimizer)]] = [p.grad.detach().clone() for p in params]

    hook = register_optimizer_step_pre_hook(keep)
    try:
        with update_precision(precision), simulated(simulate):
            agent.update(batch)
    finally:
        hook.remove()
    return grads


def compare(grads: list, reference: list) -> tuple[float, float]:
    """Relative distance of all of a network's gradients to the reference's, and the fraction of
    gradient entries equal to the reference's to the bit."""
    flat, ref = torch.cat([g.flatten() for g in grads]), torch.cat([g.flatten() for g in reference])
    return ((flat - ref).norm() / ref.norm()).item(), (flat == ref).float().mean().item()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="FetchPush")
    parser.add_argument("--agent", default="her", help="a TD3 agent (all but wgcsl)")
    parser.add_argument("--cycles", type=int, default=5, help="fp32 training before the check")
    parser.add_argument("--seed", type=int, default=111)
    args = parser.parse_args()
    set_torch_threads(1)
    spec = task_spec(args.task)
    Agent = agent_class(args.agent)
    agent = Agent(spec, build_config(Agent, {}), seed=args.seed)
    budget = with_settings(get_budget("paper"), {"epochs": "1"})
    with Trainer(agent, budget, args.seed) as trainer:
        trainer.collect_random()
        for _ in range(args.cycles):
            trainer.run_cycle(more=False)
    state, batch = copy.deepcopy(agent.state_dict()), agent.sample()  # not the live tensors
    print(
        f"{args.agent} on {spec.name}, seed {args.seed}, after {args.cycles} fp32 cycles; this CPU "
        f"{'has' if cpu_has_bf16_units() else 'has no'} bf16 matrix units"
    )

    ways = {"fp32": ("fp32", False), "bf16": ("bf16", False), "simulated": ("bf16", True)}
    grads, seconds = {}, {}
    for way, (precision, simulate) in ways.items():
        start = time.perf_counter()
        grads[way] = one_update(agent, state, batch, precision, simulate)
        seconds[way] = time.perf_counter() - start
    print("one update: " + ", ".join(f"{way} {s * 1000:.0f} ms" for way, s in seconds.items()))
    print("\ngradients against those of torch's bf16 kernels")
    print("| network | way | relative distance | entries equal to the bit |")
    print("|---|---|---|---|")
    for net in ("critic", "actor"):
        for way in ("simulated", "fp32"):
            distance, equal = compare(grads[way][net], grads["bf16"][net])
            print(f"| {net} | {way} | {distance:.2e} | {equal:.1%} |")


if __name__ == "__main__":
    main()
