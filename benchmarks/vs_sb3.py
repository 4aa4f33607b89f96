"""Wall time of one cycle of the study's protocol: gcrl-bench next to Stable-Baselines3.

    pip install stable-baselines3==2.9.2   # for this script only; gcrl-bench never imports it
    python benchmarks/vs_sb3.py [--task FetchPush] [--repeats 5] [--cycles 4] [--threads 2]
                                [--overlap-threads 1]

A cycle is 12 episodes of 50 steps and 40 updates at batch 1024, with 3 x 256 networks, Gaussian
action noise 0.2 and HER "future" relabelling (4 relabelled goals per real one, p = 0.8). The
sides run alternately in this one process after the same 100 random episodes:

- gcrl-bench HER serial fp32 (the study's loop), and HER with --overlap, in fp32 and in bf16,
  its learner on --threads and on --overlap-threads torch threads, and where a C++ compiler is
  found, with --overlap --precision bf16 --compile on --overlap-threads;
- SB3 TD3 + HerReplayBuffer over 12 DummyVecEnv copies of the same gymnasium-robotics env
  (`collect_rollouts` of 50 steps per copy, then `train(40, 1024)`), once on the stock env
  (`gym.make`, what an SB3 user runs; the ratios are against this side) and once on gcrl-bench's
  adapter of it, which gives the same observations faster ("our env");
- the raw parts: 600 bare env steps with random actions and 40 bare TD3 updates
  (benchmarks/throughput.py).

Each repetition times the last --cycles of --cycles + 2 consecutive cycles of each side, so that
every side is measured in its steady state, as a run's 50 cycles an epoch go: its caches warm
again after the other sides ran, and an overlapping run's next episodes collected during its own
training, not during another side's. Printed: min / median / max seconds per cycle, and ratios
of medians.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np
import torch

from gcrl_bench.baselines.compiled import compiler_missing
from gcrl_bench.baselines.precision import cpu_has_bf16_units
from gcrl_bench.envs import task_spec
from gcrl_bench.run.budgets import get_budget
from gcrl_bench.run.plugins import agent_class
from gcrl_bench.run.trainer import Trainer

EPISODES, UPDATES, BATCH = 12, 40, 1024


def gcrl_side(task: str, overlap: bool, precision: str, compiled: bool):
    cls = agent_class("her")
    agent = cls(task_spec(task), cls.Config(), seed=0)
    trainer = Trainer(
        agent, get_budget("paper"), 0, overlap=overlap, precision=precision, compiled=compiled
    )
    trainer.collect_random()
    # warm-up (and compilation); leaves an overlapping run's next cycle in flight
    trainer.run_cycle(more=overlap)
    return trainer, lambda: trainer.run_cycle(more=True)


def sb3_side(task: str, threads: int, adapter: bool):
    """SB3 on gymnasium-robotics' stock env, or (`adapter`) on gcrl-bench's faster adapter of the
    same env, so that the loops compare on equal env steps too."""
    from stable_baselines3 import TD3, HerReplayBuffer
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv

    from gcrl_bench.envs.robotics import _import_gymnasium_robotics, make_robotics_env

    gym.register_envs(_import_gymnasium_robotics())
    env_id, horizon = task_spec(task).kwargs["env_id"], task_spec(task).horizon

    def build() -> gym.Env:
        if adapter:
            return gym.wrappers.TimeLimit(make_robotics_env(env_id), horizon)
        return gym.make(env_id)

    env = DummyVecEnv([build] * EPISODES)
    dim = env.action_space.shape[0]
    model = TD3(
        "MultiInputPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=1_000_000,
        learning_starts=100 * 50,  # the 100 random episodes
        batch_size=BATCH,
        tau=0.005,
        gamma=0.98,
        train_freq=(50, "step"),  # 50 steps of each copy: 12 episodes
        gradient_steps=UPDATES,
        action_noise=NormalActionNoise(np.zeros(dim), 0.2 * np.ones(dim)),
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        policy_kwargs={"net_arch": [256, 256, 256]},
        policy_delay=2,
        target_policy_noise=0.0,
        seed=0,
        device="cpu",
    )
    torch.set_num_threads(threads)  # SB3 sets its own on construction
    _, callback = model._setup_learn(10**8, callback=None)

    def cycle() -> None:
        model.collect_rollouts(
            model.env,
            callback=callback,
            train_freq=model.train_freq,
            replay_buffer=model.replay_buffer,
            action_noise=model.action_noise,
            learning_starts=model.learning_starts,
        )
        model.train(gradient_steps=UPDATES, batch_size=BATCH)

    while model.num_timesteps < model.learning_starts:
        model.collect_rollouts(
            model.env,
            callback,
            model.train_freq,
            model.replay_buffer,
            model.action_noise,
            model.learning_starts,
        )
    return cycle


def raw_parts(task: str):
    """Seconds of 600 bare env steps and of 40 bare TD3 updates, each timed on its own."""
    from throughput import bare_update_rate, raw_env_rate

    cls = agent_class("her")
    agent = cls(task_spec(task), cls.Config(), seed=0)
    steps = EPISODES * agent.spec.horizon
    return lambda: (steps / raw_env_rate(task, steps), UPDATES / bare_update_rate(agent, UPDATES))


def cpu_ticks() -> tuple[int, int]:
    """(all, stolen) CPU ticks since boot: a virtual machine's host may take cores from it, which
    slows every side at once and makes the seconds, not the ratios, incomparable across runs."""
    with open("/proc/stat") as stat:
        fields = [int(value) for value in stat.readline().split()[1:]]
    return sum(fields), fields[7]


def timed(cycle, cycles: int) -> float:
    """Seconds per cycle over the last `cycles` of `cycles` + 2 consecutive cycles."""
    cycle()
    cycle()
    start = time.perf_counter()
    for _ in range(cycles):
        cycle()
    return (time.perf_counter() - start) / cycles


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="FetchPush")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cycles", type=int, default=4, help="timed cycles per repetition")
    parser.add_argument("--threads", type=int, default=os.cpu_count(), help="torch threads")
    parser.add_argument(
        "--overlap-threads",
        type=int,
        default=max(1, os.cpu_count() - 1),
        help="torch threads of the overlapping learner, whose collector takes a core "
        "(default: cores - 1); its sides run with --threads too",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    trainers, sides = [], {}  # name -> (one cycle, torch threads)
    overlap_threads = sorted({args.threads, args.overlap_threads}, reverse=True)
    gcrl_sides = [  # name, overlap, precision, compiled, torch threads
        ("serial fp32", False, "fp32", False, [args.threads]),
        ("--overlap fp32", True, "fp32", False, overlap_threads),
        ("--overlap bf16", True, "bf16", False, overlap_threads),
    ]
    if not compiler_missing():
        gcrl_sides.append(("--overlap bf16 --compile", True, "bf16", True, [args.overlap_threads]))
    for name, overlap, precision, compile_, threads in gcrl_sides:
        torch.set_num_threads(min(threads))  # compiled kernels are built for these threads
        trainer, cycle = gcrl_side(args.task, overlap, precision, compile_)
        trainers.append(trainer)
        for count in threads:
            sides[f"gcrl-bench {name}, {count} thr"] = (cycle, count)
    sb3_name = f"SB3 TD3 + HER, {args.threads} thr"
    sides[sb3_name] = (sb3_side(args.task, args.threads, adapter=False), args.threads)
    sides[f"{sb3_name}, our env"] = (sb3_side(args.task, args.threads, adapter=True), args.threads)
    torch.set_num_threads(args.threads)
    raw = raw_parts(args.task)
    times: dict[str, list[float]] = {name: [] for name in sides}
    raw_times: list[tuple[float, float]] = []
    ticks_before = cpu_ticks() if os.path.exists("/proc/stat") else None
    for repeat in range(args.repeats):
        for name, (cycle, threads) in sides.items():
            torch.set_num_threads(threads)
            times[name].append(timed(cycle, args.cycles))
        torch.set_num_threads(args.threads)
        raw_times.append(raw())
        line = ", ".join(f"{name} {values[-1]:.2f}" for name, values in times.items())
        print(f"repetition {repeat + 1}: {line} s", flush=True)
    for trainer in trainers:
        trainer.close()
    times["raw parts (env + bare TD3)"] = [env + updates for env, updates in raw_times]

    bf16 = "with" if cpu_has_bf16_units() else "without"
    if ticks_before is not None:
        (total, stolen), (total_before, stolen_before) = cpu_ticks(), ticks_before
        share = (stolen - stolen_before) / max(1, total - total_before)
        print(f"CPU time the host took from this machine while measuring: {share:.1%}")
    print(
        f"{args.task}, one cycle ({EPISODES} episodes x 50 steps + {UPDATES} updates at batch "
        f"{BATCH}), {args.repeats} repetitions of {args.cycles} cycles, {args.threads} torch "
        f"threads, {os.cpu_count()} cores, a CPU {bf16} bf16 units"
    )
    sb3 = statistics.median(times[sb3_name])
    raw_median = statistics.median(times["raw parts (env + bare TD3)"])
    width = max(map(len, times))
    print(
        f"{'side':<{width}} {'min':>6} {'median':>7} {'max':>6}  {'SB3 / it':>8}  {'it / raw':>8}"
    )
    for name, values in times.items():
        median = statistics.median(values)
        print(
            f"{name:<{width}} {min(values):6.2f} {median:7.2f} {max(values):6.2f}  "
            f"{sb3 / median:7.2f}x  {median / raw_median:7.2f}x"
        )
    env_part = statistics.median(t[0] for t in raw_times)
    update_part = statistics.median(t[1] for t in raw_times)
    print(f"raw parts: {env_part:.2f} s for 600 env steps, {update_part:.2f} s for 40 updates")


if __name__ == "__main__":
    main()
