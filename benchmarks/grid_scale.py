"""How a grid agent's learning depends on the room's size: the same protocol on n x n grids.

    python benchmarks/grid_scale.py --agent her --sizes 9 15 --epochs 5

Trains the agent on empty grids of each size (`grid_task(n)`: n x n free cells, horizon 3n,
the study's paper protocol: 10 cycles of 12 episodes and 40 batches an epoch) and after every
epoch prints its test success next to the diagnosis of `grid_diagnosis.py` (TD3 agents only):
how often the actor's greedy move and the critic's best move bring the agent closer to the goal,
over all states, how often the actor stays when on the goal (an actor that steps off oscillates
and ends about half its episodes off the goal), the critic's margin for stay there (Q of stay
minus the best move's; 1 when optimal), and the largest share one move takes among the
actor's greedy moves (about 0.25 for a policy that follows the goal; near 1 for one that ignores
it).

`--bootstrap critic` swaps the target actor pi'(s', g) in every target for the target critic's
own best move, argmax_a min(Q1', Q2')(s', a, g) (Q-learning's max; not the study's algorithm).
If the critic then ranks the moves right where it did not, the one-step failure lies in
bootstrapping from an actor that does not follow the critic, not in the critic's fitting.

For MMHER it also prints how often its learned model's imagined rewards differ from the room's
on a replay batch. `--model true` makes it imagine through the room's exact dynamics instead (the
model still trains, so every random draw stays the same): if MMHER does no better, its imagined
term costs what it costs by its rollouts of pi', not by the model's errors.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch
from grid_diagnosis import ON_GOAL, diagnose, q_of_every_move

from gcrl_bench.baselines.agents.mmher import MMHER, Dynamics, mmher_target
from gcrl_bench.baselines.sampler import Batch, sample_windows
from gcrl_bench.baselines.td3 import GoalTD3
from gcrl_bench.baselines.threads import set_torch_threads
from gcrl_bench.envs import grid_task
from gcrl_bench.envs.grid import ACTION_NAMES, MOVES
from gcrl_bench.run.budgets import BUDGETS
from gcrl_bench.run.plugins import agent_class, build_config, recorded_n
from gcrl_bench.run.trainer import Trainer


def with_critic_bootstrap(Agent: type[GoalTD3]) -> type[GoalTD3]:
    """Agent, bootstrapping from the target critic's best move instead of the target actor's."""

    class CriticBootstrap(Agent):
        def target_action(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
            q = q_of_every_move(self.critic_target, self.inputs(obs, goal), self.spec.action_dim)
            return torch.eye(self.spec.action_dim)[q.argmax(-1)]

    return CriticBootstrap


def room_dynamics(size: int) -> Dynamics:
    """The exact step of the size x size room on one-hot actions: s' = clip(s + move, 1, size)."""
    moves = torch.tensor(MOVES, dtype=torch.float32)  # [actions, 2], (dx, dy)

    def step(obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return (obs + action @ moves).clamp(1, size)  # the walls stop the agent

    return step


def with_true_dynamics(Agent: type[MMHER], size: int) -> type[MMHER]:
    """MMHER, imagining through the exact dynamics of the size x size room, not its model."""
    room_step = room_dynamics(size)

    class TrueDynamics(Agent):
        def target(self, batch: Batch) -> torch.Tensor:
            return mmher_target(
                batch,
                room_step,
                self.target_action,
                self.bootstrap_value,
                self.imagined_reward,
                self.gamma,
                self.config.n_steps,
                self.config.alpha,
            )

    return TrueDynamics


@torch.no_grad()
def imagined_reward_errors(agent: MMHER, size: int, batch_size: int = 1024) -> float:
    """How often the learned model's imagined rewards differ from the room's, on a replay batch.

    Both roll pi' for n - 1 steps from the same real s_{t+1}, each through its own dynamics;
    the share of the n - 1 rewards r(phi(s^_i), g) that differ. Its own random draws, so the
    agent's training is untouched.
    """
    if agent.config.n_steps == 1:
        return float("nan")  # nothing is imagined
    batch = sample_windows(
        agent.buffer,
        batch_size,
        1,
        agent.config.relabel_prob,
        agent.reward_fn,
        np.random.default_rng(0),
    )
    start, goal = torch.as_tensor(batch.next_obs[:, 0]), torch.as_tensor(batch.goal)
    rewards = []
    for dynamics in (agent.model, room_dynamics(size)):
        s, states = start, []
        for _ in range(agent.config.n_steps - 1):
            s = dynamics(s, agent.target_action(s, goal))
            states.append(s)
        rewards.append(agent.imagined_reward(torch.stack(states, dim=1), goal))
    return (rewards[0] != rewards[1]).float().mean().item()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agent", default="her")
    parser.add_argument("--steps", type=int, default=None, help="n of a multi-step agent")
    parser.add_argument("--sizes", type=int, nargs="+", default=[9, 15])
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--seed", type=int, default=111)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--bootstrap", choices=("actor", "critic"), default="actor")
    parser.add_argument("--model", choices=("learned", "true"), default="learned")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    set_torch_threads(args.threads)
    Agent = agent_class(args.agent)
    if not issubclass(Agent, GoalTD3):
        raise SystemExit("the diagnosis reads twin critics: pick a TD3 agent")
    if args.bootstrap == "critic":
        Agent = with_critic_bootstrap(Agent)
    if args.model == "true" and not issubclass(Agent, MMHER):
        raise SystemExit("--model true replaces MMHER's world model: pick mmher")
    overrides = dict(item.split("=", 1) for item in args.set)
    budget = dataclasses.replace(BUDGETS["paper"], epochs=args.epochs)
    has_model = issubclass(Agent, MMHER)

    print(
        f"{args.agent} (steps {args.steps}), seed {args.seed}, {budget.name} protocol, "
        f"bootstrap from the target {args.bootstrap}"
        + (f", {args.model} model" if has_model else "")
    )
    columns = [
        "grid",
        "epoch",
        "updates",
        "success",
        "actor right",
        "critic right",
        "stays on goal",
        "stay margin",
        "top move",
    ]
    columns += ["model's rewards wrong"] * has_model + ["s"]
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    for size in args.sizes:
        spec = grid_task(size)
        SizedAgent = with_true_dynamics(Agent, size) if args.model == "true" else Agent
        config = build_config(Agent, {**dict(recorded_n(Agent, args.steps)), **overrides})
        agent = SizedAgent(spec, config, seed=args.seed)
        trainer, start = Trainer(agent, budget, args.seed), time.perf_counter()
        for _ in range(budget.epochs):
            record = trainer.run_epoch()
            found = diagnose(agent, spec)
            top = found["actor moves"].argmax()
            cells = [
                f"{size}x{size}",
                record.epoch,
                record.updates,
                f"{record.success_rate:.2f}",
                f"{found['actor overall']:.2f}",
                f"{found['critic overall']:.2f}",
                f"{found['actor'][ON_GOAL]:.2f}",
                f"{found['stay margin']:.2f}",
                f"{ACTION_NAMES[top]} {found['actor moves'][top]:.2f}",
            ]
            if has_model:
                cells.append(f"{imagined_reward_errors(agent, size):.3f}")
            cells.append(f"{time.perf_counter() - start:.0f}")
            print("| " + " | ".join(map(str, cells)) + " |", flush=True)


if __name__ == "__main__":
    main()
