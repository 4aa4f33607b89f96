"""Where a grid agent goes wrong: its critic's ranking of the moves against its actor's choice.

    python benchmarks/grid_diagnosis.py results/grid/runs/GridEmpty25/her/seed111

Loads the run's last checkpoint (a run keeps one until it finishes; copy checkpoint.pkl aside to
look at a finished run's last epoch) with the agent and settings of its config.json. For 40 goals
drawn with a fixed seed and every free cell as the state, a move is right when it brings the agent
closer to the goal (stay, on the goal). It prints, by distance to the goal (the goal cell on its
own: an actor that leaves it oscillates there and ends half its episodes off it), the fraction of
states where the actor's greedy move is right and where the critic's best move,
argmax_a min(Q1, Q2)(s, a, g), is right, and the critic's value Q(s, pi(s, g), g) against the
optimal return -(1 - gamma^d) / (1 - gamma). A critic that ranks the moves right while the
actor does not points at the actor's update; a critic near chance (about 0.4 away from the
axes) at the critic's.
"""

from __future__ import annotations

import argparse
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gcrl_bench.baselines.td3 import GoalTD3
from gcrl_bench.envs import task_spec
from gcrl_bench.envs.grid import ACTION_NAMES, MOVES, STAY
from gcrl_bench.run.plugins import agent_class
from gcrl_bench.run.records import read_json

BUCKET = 5  # distances are grouped 1-4, 5-9, ...
ON_GOAL = -1  # the goal cell has a group of its own: the only state where stay is right


def bucket_label(bucket: int) -> str:
    return "on goal" if bucket == ON_GOAL else f"{max(bucket, 1)}-{bucket + BUCKET - 1}"


def q_of_every_move(critic, x: torch.Tensor, action_dim: int) -> torch.Tensor:
    """min(Q1, Q2)(s, a, g) for each one-hot action a: [..., action_dim] for inputs x [..., in]."""
    one_hots = torch.eye(action_dim)
    return torch.stack([critic.min_q(x, a.expand(*x.shape[:-1], -1)) for a in one_hots], -1)


def load_agent(run: Path):
    config = read_json(run / "config.json", ("agent", "task", "config"))
    if not (run / "checkpoint.pkl").exists():
        raise SystemExit(f"{run} has no checkpoint.pkl (a finished run deletes it)")
    with open(run / "checkpoint.pkl", "rb") as file:
        state = pickle.load(file)["trainer"]
    Agent = agent_class(config["agent"])
    spec = task_spec(config["task"])
    if not spec.discrete or not issubclass(Agent, GoalTD3):
        raise SystemExit("it diagnoses TD3 agents (twin critics) on grid tasks")
    agent = Agent(spec, Agent.Config(**config["config"]), seed=0)  # the run's resolved settings
    agent.load_state_dict(state["agent"])
    return agent, spec, state["updates"]


def diagnose(agent, spec, goals: int = 40, seed: int = 0) -> dict[str, Any]:
    side = spec.kwargs["size"]  # free cells (x, y) in [1, size]
    cells = np.array([(x, y) for x in range(1, side + 1) for y in range(1, side + 1)], np.float32)
    moves = np.array(MOVES, np.float32)
    right: dict[str, dict[int, list]] = {"actor": {}, "critic": {}}
    values, optimal, actor_moves, stay_margins = [], [], [], []
    rng = np.random.default_rng(seed)
    for goal in cells[rng.choice(len(cells), min(goals, len(cells)), replace=False)]:
        g = np.repeat(goal[None], len(cells), 0)
        d = np.abs(cells - goal).sum(-1)
        with torch.no_grad():
            x = agent.inputs(torch.as_tensor(cells), torch.as_tensor(g))
            q_each = q_of_every_move(agent.critic, x, spec.action_dim)
        choices = {
            "actor": agent.act(cells, g, "greedy")[0].argmax(-1),
            "critic": q_each.argmax(-1).numpy(),
        }
        actor_moves.append(choices["actor"])
        on_goal = q_each[torch.as_tensor(d == 0)][0]  # [action_dim], Q of each action on the goal
        stay_margins.append((on_goal[STAY] - on_goal[:STAY].max()).item())  # STAY is last
        for who, action in choices.items():
            d_next = np.abs(np.clip(cells + moves[action], 1, side) - goal).sum(-1)
            ok = np.where(d == 0, d_next == 0, d_next < d)
            buckets = np.where(d == 0, ON_GOAL, d.astype(int) // BUCKET * BUCKET)
            for bucket, is_right in zip(buckets, ok, strict=True):
                right[who].setdefault(int(bucket), []).append(is_right)
        values.append(agent.q_value(cells, g))
        optimal.append(-(1 - spec.gamma**d) / (1 - spec.gamma))
    q, v = np.concatenate(values), np.concatenate(optimal)
    moves_taken = np.bincount(np.concatenate(actor_moves), minlength=spec.action_dim)
    return {
        **{who: {k: float(np.mean(b)) for k, b in sorted(r.items())} for who, r in right.items()},
        **{
            f"{who} overall": float(np.mean([x for b in r.values() for x in b]))
            for who, r in right.items()
        },
        "actor moves": moves_taken / moves_taken.sum(),  # share of each action, all states
        # Q(g, stay) - max over moves of Q(g, move), on the goal cell; optimal: 1 (one -1 step)
        "stay margin": float(np.mean(stay_margins)),
        "value": {"mean": q.mean(), "optimal": v.mean(), "corr": np.corrcoef(q, v)[0, 1]},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a run folder: RESULTS/runs/TASK/LABEL/seedN")
    args = parser.parse_args()
    agent, spec, updates = load_agent(args.run)
    result = diagnose(agent, spec)
    print(f"{args.run} after {updates} updates")
    buckets = list(result["actor"])
    print("| distance | " + " | ".join(bucket_label(b) for b in buckets) + " |")
    print("|---|" + "---|" * len(buckets))
    for who in ("actor", "critic"):
        print(f"| {who} right | " + " | ".join(f"{result[who][b]:.2f}" for b in buckets) + " |")
    value = result["value"]
    print(
        f"Q(s, pi(s, g), g): mean {value['mean']:.2f}, optimal {value['optimal']:.2f}, "
        f"correlation {value['corr']:.2f}"
    )
    print(f"critic's margin for stay on the goal: {result['stay margin']:.2f} (optimal 1.00)")
    shares = zip(ACTION_NAMES, result["actor moves"], strict=True)
    print("actor's greedy moves: " + ", ".join(f"{name} {share:.2f}" for name, share in shares))


if __name__ == "__main__":
    main()
