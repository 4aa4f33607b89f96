"""The floor of every task: the test success of a uniformly random policy.

    python benchmarks/random_floor.py                    # the suite's tasks, 120 episodes each
    python benchmarks/random_floor.py --tasks FetchPush --episodes 500

Success is measured as the trainer measures it (is_success at an episode's last step), with the
task's own action space sampled uniformly at every step. An agent whose success stays at this
number has learnt nothing; where the floor is high (a goal often reached by chance) a learning
curve must be read against it. Needs only the environments (no torch).
"""

from __future__ import annotations

import argparse
import math
import time

from gcrl_bench import envs


def random_success(task: str, episodes: int, seed: int) -> tuple[float, float]:
    """The fraction of random episodes successful at their last step, and env steps per second."""
    env = envs.make(task, seed=seed)
    env.action_space.seed(seed)
    successes, steps, start = 0, 0, time.perf_counter()
    for _ in range(episodes):
        env.reset()
        truncated, info = False, {}
        while not truncated:
            _, _, _, truncated, info = env.step(env.action_space.sample())
            steps += 1
        successes += bool(info["is_success"])
    env.close()
    return successes / episodes, steps / (time.perf_counter() - start)


def wilson(p: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a proportion: unlike p +- z sd, not [0, 0] at p = 0."""
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="suite", help="tasks or suites, as gcrl-bench run's")
    parser.add_argument("--episodes", type=int, default=120, help="episodes per task")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print("| task | random success | 95% interval | episodes | env steps/s |")
    print("|---|---|---|---|---|")
    for task in envs.resolve_tasks(args.tasks):
        p, speed = random_success(task, args.episodes, args.seed)
        low, high = wilson(p, args.episodes)
        print(f"| {task} | {p:.3f} | [{low:.3f}, {high:.3f}] | {args.episodes} | {speed:,.0f} |")


if __name__ == "__main__":
    main()
