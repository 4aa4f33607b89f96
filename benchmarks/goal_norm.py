"""Goal normalization: the suite's statistics against the study's code's, on the random episodes
that start every run.

    python benchmarks/goal_norm.py                         # the Fetch and Hand tasks, seed 111
    python benchmarks/goal_norm.py --tasks FetchPickAndPlace --seed 222
    python benchmarks/goal_norm.py --learn FetchPickAndPlace --epochs 20 --record FILE

The learner normalizes goals by running statistics, then clips them to +-5 standard deviations.
The suite updates the statistics with each stored episode's desired goal and all T + 1 of its
achieved goals, so desired goals are 1 in T + 2 of the data. The study's code (baselines' HER)
updates them with a relabelled sample of the episode's transitions, as training sees them: each
goal the achieved goal of a later step with probability 0.8, else the desired goal (1 in 5).
Where the object seldom moves in random episodes, the achieved goals barely spread, so the
suite's statistics are narrow, and desired goals away from the object's start (in the air, far
along the table) are clipped. This prints, for each way, the goals' standard deviation per
component and the share of the next 120 episodes' desired goals with a component at the clip.
`--learn` trains HER at the study's protocol with the study's code's goal statistics, appending
each epoch's record to FILE, to set beside a run of the suite's own (benchmarks/results/runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np

from gcrl_bench.baselines.agents.her import HER
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.baselines.normalizer import RunningNormalizer
from gcrl_bench.baselines.threads import set_torch_threads
from gcrl_bench.budgets import get_budget
from gcrl_bench.collect import collect
from gcrl_bench.envs import task_spec
from gcrl_bench.trainer import Trainer, seeded_envs

TASKS = ("FetchPush", "FetchPickAndPlace", "FetchSlide", "HandManipulateBlockRotateXYZ")
RANDOM_EPISODES = 100  # Table 1: the episodes of random actions before learning


def relabelled_goals(
    goal: np.ndarray, achieved: np.ndarray, relabel_prob: float, rng: np.random.Generator
) -> np.ndarray:
    """T goals per episode as the study's code draws them for its statistics: for a uniform
    step t, ag_{t'} of a uniform later step t' in [t+1, T] with probability relabel_prob, else
    the desired goal. goal [E, g], achieved [E, T+1, g] -> [E * T, g]."""
    E, T = achieved.shape[0], achieved.shape[1] - 1
    episode = np.repeat(np.arange(E), T)  # [E*T]
    t = rng.integers(T, size=E * T)
    later = t + 1 + (rng.random(E * T) * (T - t)).astype(np.int64)  # in [t+1, T]
    relabel = rng.random(E * T) < relabel_prob
    return np.where(relabel[:, None], achieved[episode, later], goal[episode])


def clipped_share(norm: RunningNormalizer, goals: np.ndarray) -> float:
    """The share of goals [N, g] with a component at the normalizer's clip."""
    z = (np.clip(goals, -norm.raw_clip, norm.raw_clip) - norm.mean.numpy()) / norm.std.numpy()
    return float((np.abs(z) >= norm.clip).any(axis=1).mean())


def compare(task: str, seed: int) -> dict[str, tuple[np.ndarray, float]]:
    spec = task_spec(task)
    agent = HER(spec, HER.Config(), seed=seed)
    envs = seeded_envs(spec, 12, seed * 1000)
    suite, study = RunningNormalizer(spec.goal_dim), RunningNormalizer(spec.goal_dim)
    rng = np.random.default_rng(seed)
    for _ in range(math.ceil(RANDOM_EPISODES / len(envs))):
        episodes = collect(envs, agent, "random").episodes
        achieved = episodes.achieved_goals
        suite.update(np.concatenate([episodes.goal, achieved.reshape(-1, spec.goal_dim)]))
        study.update(relabelled_goals(episodes.goal, achieved, agent.config.relabel_prob, rng))
    test = np.concatenate(
        [collect(envs, agent, "random").episodes.goal for _ in range(10)]
    )  # [120, g] the desired goals of the next 120 episodes
    return {
        way: (norm.std.numpy(), clipped_share(norm, test))
        for way, norm in (("suite", suite), ("study's code", study))
    }


class HERStudyGoalStats(HER):
    """HER whose goal statistics are the study's code's: a relabelled sample of each stored
    episode, drawn from a generator of its own, so every other draw is the suite's."""

    def __init__(self, spec, config, seed):
        super().__init__(spec, config, seed)
        self.stats_rng = np.random.default_rng([seed, 2])

    def store(self, episodes: Episodes) -> None:
        self.buffer.add(episodes)
        self.obs_norm.update(episodes.obs)
        goals = relabelled_goals(
            episodes.goal, episodes.achieved_goals, self.config.relabel_prob, self.stats_rng
        )
        self.goal_norm.update(goals)


def learn(task: str, epochs: int, seed: int, record: str) -> None:
    set_torch_threads(1)  # as the suite's runs in benchmarks/results
    spec = task_spec(task)
    agent = HERStudyGoalStats(spec, HER.Config(), seed=seed)
    budget = dataclasses.replace(get_budget("paper"), epochs=epochs)
    with Trainer(agent, budget, seed) as trainer, open(record, "a") as out:
        while not trainer.done:
            epoch = trainer.run_epoch().to_dict()
            line = {"task": task, "seed": seed, "goal_stats": "study's code", **epoch}
            out.write(json.dumps(line) + "\n")
            out.flush()
            print(f"{task} seed {seed} epoch {epoch['epoch']}: success {epoch['success_rate']:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default=",".join(TASKS), help="comma list of tasks")
    parser.add_argument("--seed", type=int, default=111)
    parser.add_argument("--learn", metavar="TASK", help="train HER with the study's statistics")
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--record", default="goal_norm.jsonl", help="--learn's epoch records")
    args = parser.parse_args()
    if args.learn:
        learn(args.learn, args.epochs, args.seed, args.record)
        return
    print("| task | statistics from | goal std (first 3 components) | desired goals clipped |")
    print("|---|---|---|---|")
    for task in args.tasks.split(","):
        for way, (std, share) in compare(task, args.seed).items():
            shown = ", ".join(f"{s:.3f}" for s in std[:3])
            print(f"| {task} | {way} | {shown} | {share:.0%} |", flush=True)


if __name__ == "__main__":
    main()
