"""Env steps per second of every task with random actions, single process.

    python benchmarks/env_speed.py [--steps 5000]

Measures `gcrl_bench.envs.make(task)` (the GoalTask interface, resets included) and, for the
tasks that wrap gymnasium-robotics, that package's own env as `gym.make` builds it (its wrappers
off), so what the adapter adds or saves shows.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gcrl_bench import envs
from gcrl_bench.envs.robotics import stock_robotics_env


def steps_per_second(env, spec: envs.TaskSpec, steps: int) -> float:
    """Random-action steps per second, resetting every `spec.horizon` steps."""
    discrete, action_dim = spec.discrete, spec.action_dim
    rng = np.random.default_rng(0)
    if discrete:
        actions = rng.integers(action_dim, size=steps)
    else:
        actions = rng.uniform(-1, 1, (steps, action_dim)).astype(np.float32)
    env.reset(seed=0)
    start = time.perf_counter()
    for step, action in enumerate(actions, start=1):
        env.step(action)
        if step % spec.horizon == 0:
            env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    print(f"{'task':<30} {'GoalTask steps/s':>17} {'stock env steps/s':>18}")
    for spec in envs.TASKS:
        task_env = envs.make(spec.name)
        rate = steps_per_second(task_env, spec, args.steps)
        stock = ""
        if spec.family in ("fetch", "hand"):
            env = stock_robotics_env(spec.kwargs["env_id"])
            stock = f"{steps_per_second(env, spec, args.steps):18.0f}"
        print(f"{spec.name:<30} {rate:17.0f} {stock:>18}", flush=True)


if __name__ == "__main__":
    main()
