"""Goal normalization: the statistics the suite takes (the study's code's) against those it took
before, on the random episodes that start every run.

    python benchmarks/goal_norm.py                         # the Fetch and Hand tasks, seed 111
    python benchmarks/goal_norm.py --tasks FetchPickAndPlace --seed 222

The learner normalizes goals by running statistics, then clips them to +-5 standard deviations.
As the study's code (baselines' HER) does, it updates the statistics with a relabelled sample of
each stored episode: T goals, each the achieved goal of a later step with probability 0.8, else
the desired goal (1 in 5), the goals training sees. Until 2026-12-22 the suite updated them with
each episode's desired goal and all T + 1 of its achieved goals, so desired goals were 1 in T + 2
of the data. Where the object seldom moves in random episodes, the achieved goals barely spread,
so those statistics were narrow, and desired goals away from the object's start (in the air, far
along the table) were clipped. This prints, for each way, the goals' standard deviation per
component and the share of the next 120 episodes' desired goals with a component at the clip.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from gcrl_bench.baselines.agents.her import HER
from gcrl_bench.baselines.normalizer import RunningNormalizer
from gcrl_bench.baselines.sampler import normalizer_goals
from gcrl_bench.envs import task_spec
from gcrl_bench.run.collect import collect
from gcrl_bench.run.trainer import seeded_envs

TASKS = ("FetchPush", "FetchPickAndPlace", "FetchSlide", "HandManipulateBlockRotateXYZ")
RANDOM_EPISODES = 100  # Table 1: the episodes of random actions before learning


def clipped_share(norm: RunningNormalizer, goals: np.ndarray) -> float:
    """The share of goals [N, g] with a component at the normalizer's clip."""
    z = (np.clip(goals, -norm.raw_clip, norm.raw_clip) - norm.mean.numpy()) / norm.std.numpy()
    return float((np.abs(z) >= norm.clip).any(axis=1).mean())


def compare(task: str, seed: int) -> dict[str, tuple[np.ndarray, float]]:
    spec = task_spec(task)
    agent = HER(spec, HER.Config(), seed=seed)
    envs = seeded_envs(spec, 12, seed * 1000)
    former, study = RunningNormalizer(spec.goal_dim), RunningNormalizer(spec.goal_dim)
    rng = np.random.default_rng(seed)
    for _ in range(math.ceil(RANDOM_EPISODES / len(envs))):
        episodes = collect(envs, agent, "random").episodes
        achieved = episodes.achieved_goals
        former.update(np.concatenate([episodes.goal, achieved.reshape(-1, spec.goal_dim)]))
        study.update(normalizer_goals(episodes, agent.config.relabel_prob, rng))
    test = np.concatenate(
        [collect(envs, agent, "random").episodes.goal for _ in range(10)]
    )  # [120, g] the desired goals of the next 120 episodes
    ways = {"the suite's former": former, "the study's code's (the suite's)": study}
    return {way: (norm.std.numpy(), clipped_share(norm, test)) for way, norm in ways.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default=",".join(TASKS), help="comma list of tasks")
    parser.add_argument("--seed", type=int, default=111)
    args = parser.parse_args()
    print("| task | statistics from | goal std (first 3 components) | desired goals clipped |")
    print("|---|---|---|---|")
    for task in args.tasks.split(","):
        for way, (std, share) in compare(task, args.seed).items():
            shown = ", ".join(f"{s:.3f}" for s in std[:3])
            print(f"| {task} | {way} | {shown} | {share:.0%} |", flush=True)


if __name__ == "__main__":
    main()
