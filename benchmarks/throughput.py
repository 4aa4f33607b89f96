"""Throughput of the harness next to its raw parts, measured in the same process.

    python benchmarks/throughput.py [--task FetchReach] [--agent her] [--updates 200] [--threads 1]
        [--replay EPISODES]

- env steps/s: one GoalTask stepped with random actions (the raw rate) against `collect` over
  12 env copies with the agent's exploring policy (what training pays per step);
- updates/s at batch 1024: a bare TD3 step on random tensors with the same networks against
  `agent.train`, which adds sampling with relabelling, reward recomputation and normalization,
  from a replay of 120 random episodes, or of EPISODES (those 120 stored again and again: what
  sampling pays for a replay's size is memory access, whatever the episodes hold);
- ms per batch: the sampling alone (`agent.sample_batch` with the agent's window), the part of
  an update a replay's size can slow.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from gcrl_bench.baselines.td3 import GoalTD3
from gcrl_bench.envs import make, task_spec
from gcrl_bench.run.collect import collect
from gcrl_bench.run.plugins import agent_class


def raw_env_rate(task: str, steps: int) -> float:
    env, spec = make(task, seed=0), task_spec(task)
    rng = np.random.default_rng(0)
    env.reset()
    start = time.perf_counter()
    for step in range(1, steps + 1):
        action = (
            rng.integers(spec.action_dim) if spec.discrete else rng.uniform(-1, 1, spec.action_dim)
        )
        env.step(action)
        if step % spec.horizon == 0:
            env.reset()
    return steps / (time.perf_counter() - start)


def collection_rate(agent, rounds: int) -> float:
    envs = [make(agent.spec.name, seed=i) for i in range(12)]
    collect(envs, agent, "explore")  # warm-up
    start = time.perf_counter()
    for _ in range(rounds):
        collect(envs, agent, "explore")
    return rounds * 12 * agent.spec.horizon / (time.perf_counter() - start)


def bare_update_rate(agent, updates: int) -> float:
    """A complete TD3 step on random tensors with the same networks: target from the target
    networks, twin-critic step, actor step and soft update every 2. The floor for an update."""
    spec, B = agent.spec, agent.config.batch_size
    x, x_next = torch.randn(2, B, spec.obs_dim + spec.goal_dim)
    a = torch.randn(B, spec.action_dim)
    r = -torch.rand(B)

    def step(i: int) -> None:
        with torch.no_grad():
            y = r + agent.gamma * agent.critic_target.min_q(x_next, agent.actor_target(x_next))
        q1, q2 = agent.critic(x, a)
        loss = (q1 - y).pow(2).mean() + (q2 - y).pow(2).mean()
        agent.critic_optim.zero_grad()
        loss.backward()
        agent.critic_optim.step()
        if i % 2 == 0:
            pi = agent.actor(x, hard_sample=True)
            actor_loss = -agent.critic.q1(torch.cat([x, pi], -1)).mean()
            agent.actor_optim.zero_grad()
            actor_loss.backward()
            agent.actor_optim.step()
            agent.soft_update()

    for i in range(10):
        step(i)
    start = time.perf_counter()
    for i in range(updates):
        step(i)
    return updates / (time.perf_counter() - start)


def sampling_rate(agent, batches: int) -> float:
    n_steps, relabel_prob = getattr(agent.config, "n_steps", 1), agent.config.relabel_prob
    agent.sample_batch(n_steps, relabel_prob)  # warm-up
    start = time.perf_counter()
    for _ in range(batches):
        agent.sample_batch(n_steps, relabel_prob)
    return batches / (time.perf_counter() - start)


def harness_update_rate(agent, updates: int) -> float:
    agent.train(10)  # warm-up
    start = time.perf_counter()
    agent.train(updates)
    return updates / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="FetchReach")
    parser.add_argument("--agent", default="her")
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=5, help="collection rounds of 12 episodes")
    parser.add_argument("--threads", type=int, help="torch threads (default: torch's own)")
    parser.add_argument(
        "--replay", type=int, default=120, help="episodes in the replay while updates are timed"
    )
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    cls = agent_class(args.agent)
    if not issubclass(cls, GoalTD3):  # the bare step below is TD3's
        parser.error(f"--agent {args.agent}: not a TD3 agent, which the bare update is")
    agent = cls(task_spec(args.task), cls.Config(), seed=0)
    envs = [make(args.task, seed=100 + i) for i in range(12)]
    stored = [collect(envs, agent, "random").episodes for _ in range(10)]
    for episodes in stored:
        agent.store(episodes)
    for i in range(len(stored), args.replay // 12):  # copies: the same statistics, a longer replay
        agent.buffer.add(stored[i % len(stored)])

    raw = raw_env_rate(args.task, 12 * agent.spec.horizon * args.rounds)
    collecting = collection_rate(agent, args.rounds)
    sampling = sampling_rate(agent, args.updates)
    bare = bare_update_rate(agent, args.updates)
    harness = harness_update_rate(agent, args.updates)
    print(
        f"{args.agent} on {args.task}, torch threads {torch.get_num_threads()}, replay of "
        f"{agent.buffer.size} episodes"
    )
    print(
        f"  env steps/s   raw {raw:8.0f}   collecting {collecting:8.0f}   "
        f"overhead {raw / collecting - 1:+.0%}"
    )
    print(
        f"  updates/s     bare {bare:7.1f}   harness {harness:10.1f}   "
        f"overhead {bare / harness - 1:+.0%}"
    )
    print(f"  ms per update bare {1000 / bare:7.1f}   harness {1000 / harness:10.1f}")
    print(f"  ms per batch  sampling {1000 / sampling:5.2f}")


if __name__ == "__main__":
    main()
