"""What a SawyerPushAndReachEasy agent does with the puck: its success on the goals that need a
push and on those that do not.

    python benchmarks/push_diagnosis.py RESULTS/runs/SawyerPushAndReachEasy/her/seed111

Loads the run's checkpoint (a run keeps one until it finishes) with the agent and settings of
its config.json and plays greedy episodes from --episodes fixed resets. A goal needs no push
when its puck goal lies within the success distance (0.06) of where the puck starts: a policy
that brings the hand to its goal and leaves the puck alone succeeds on those goals and on no
other. For both kinds of goal it prints their share and the share of their episodes that end
in success, with the hand at its goal, with the puck at its goal, and with the puck moved more
than 1 cm from its start.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gcrl_bench.envs import make, task_spec
from gcrl_bench.envs.sawyer import SUCCESS_DISTANCE
from gcrl_bench.run.collect import collect
from gcrl_bench.run.plugins import agent_class
from gcrl_bench.run.records import RunFolder, read_json

MOVED = 0.01  # metres: a puck this far from its start was pushed
BATCH = 50  # envs stepped in lockstep


def load_agent(run: Path):
    """The run's agent as its checkpoint left it, and the epochs it had trained."""
    config = read_json(run / "config.json", ("agent", "task", "seed", "config"))
    folder = RunFolder(run.parents[3], config["task"], run.parent.name, config["seed"])
    checkpoint = folder.load_checkpoint()
    if checkpoint is None:
        raise SystemExit(f"{run} has no checkpoint (a finished run keeps none)")
    Agent = agent_class(config["agent"])
    agent = Agent(task_spec(config["task"]), Agent.Config(**config["config"]), seed=0)
    agent.load_state_dict(checkpoint["trainer"]["agent"])
    return agent, config, checkpoint["trainer"]["epoch"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder: RESULTS/runs/TASK/AGENT/seedS")
    parser.add_argument("--episodes", type=int, default=600, help="a multiple of 50")
    args = parser.parse_args()

    agent, config, epoch = load_agent(args.run)
    if config["task"] != "SawyerPushAndReachEasy":
        raise SystemExit(f"{config['task']}: this diagnoses SawyerPushAndReachEasy runs")
    envs = [make(config["task"], seed=10_000 + e) for e in range(BATCH)]
    goals, achieved, success = [], [], []
    for _ in range(args.episodes // BATCH):  # each env resets from its own seeded generator
        rollout = collect(envs, agent, "greedy")
        goals.append(rollout.episodes.goal)  # [E, 5]: hand xyz, puck xy
        achieved.append(rollout.episodes.achieved_goals)  # [E, T + 1, 5]
        success.append(rollout.success)
    goal, achieved, success = map(np.concatenate, (goals, achieved, success))
    start, end = achieved[:, 0], achieved[:, -1]

    def near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.norm(a - b, axis=-1) < SUCCESS_DISTANCE

    no_push = near(goal[:, 3:], start[:, 3:])
    moved = np.linalg.norm(end[:, 3:] - start[:, 3:], axis=-1) > MOVED
    columns = {
        "success": success > 0,
        "hand at goal": near(end[:, :3], goal[:, :3]),
        "puck at goal": near(end[:, 3:], goal[:, 3:]),
        f"puck moved > {MOVED * 100:g} cm": moved,
    }
    print(
        f"{config['task']} {config['label']} seed {config['seed']}, after epoch {epoch}: "
        f"{len(goal)} greedy episodes"
    )
    print(f"{'goals':<16}{'share':>7}" + "".join(f"{name:>20}" for name in columns))
    everything = np.ones_like(no_push)
    for name, rows in (("no push needed", no_push), ("push needed", ~no_push), ("all", everything)):
        shares = "".join(f"{column[rows].mean():>20.2f}" for column in columns.values())
        print(f"{name:<16}{rows.mean():>7.2f}{shares}")


if __name__ == "__main__":
    main()
