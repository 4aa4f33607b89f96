"""What each TD3 agent's critic target costs per update, next to HER's.

    python benchmarks/target_cost.py --runs FetchReach:3 GridEmpty25:3 GridEmpty25:10 --threads 1

For each TASK:N (N the window of the multi-step agents) every agent is built on the same replay
(100 random and 12 exploring episodes) and timed on one shared batch of 1024 transitions:
`agent.update(batch)` (for MMHER this includes its world-model step), the target alone
(`agent.clipped_target(batch)`), and for MMHER one world-model step by itself. Rounds go over
the agents in turn, so that other load on the machine hits them alike; the first two are warm-up,
and an even number of timed rounds puts half the updates on delayed actor steps. Medians go to
OUT/cost.csv (OUT defaults to results/cost, git-ignored). Use --threads 1 on a shared machine.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import torch

from gcrl_bench.baselines.agents.mmher import MMHER
from gcrl_bench.baselines.td3 import GoalTD3
from gcrl_bench.envs import task_spec
from gcrl_bench.run.collect import collect
from gcrl_bench.run.plugins import builtin_agents
from gcrl_bench.run.trainer import seeded_envs

AGENTS = builtin_agents()
TD3_AGENTS = [name for name, Agent in AGENTS.items() if issubclass(Agent, GoalTD3)]


def parse_run(text: str) -> tuple[str, int]:
    task, _, n = text.partition(":")
    return task, int(n or 3)


def build(name: str, task: str, n: int) -> GoalTD3:
    Agent = AGENTS[name]
    settings = {} if name == "her" else {"n_steps": n}  # HER's window is one step whatever n is
    return Agent(task_spec(task), Agent.Config(**settings), seed=0)


def time_ms(step: Callable[[], object]) -> float:
    start = time.perf_counter()
    step()
    return 1000 * (time.perf_counter() - start)


def pieces(agent: GoalTD3, batch) -> dict[str, Callable[[], object]]:
    timed = {"update": partial(agent.update, batch), "target": partial(agent.clipped_target, batch)}
    if isinstance(agent, MMHER):
        timed["model_step"] = partial(agent.train_model, 1)
    return timed


def measure(task: str, n: int, names: list[str], repeats: int) -> list[dict]:
    agents = [build(name, task, n) for name in names]
    windows = build("mher", task, n)  # any multi-step agent samples n-step windows
    envs = seeded_envs(task, 12, seed=0)
    for mode in ("random", "explore"):
        episodes = collect(envs, agents[0], mode).episodes
        for agent in (windows, *agents):
            agent.store(episodes)
    batch = windows.sample()  # the same 1024 transitions for every agent
    timed = {agent.name: pieces(agent, batch) for agent in agents}
    times = {name: {key: [] for key in steps} for name, steps in timed.items()}
    for round_ in range(2 + repeats):
        for name, steps in timed.items():
            for key, step in steps.items():
                elapsed = time_ms(step)
                if round_ >= 2:
                    times[name][key].append(elapsed)
    rows = []
    for name, by_piece in times.items():
        ms = {f"{key}_ms": round(statistics.median(v), 1) for key, v in by_piece.items()}
        rows.append(
            {"task": task, "n": n, "agent": name, "batch": len(batch.obs)}
            | {"threads": torch.get_num_threads(), "update_ms": ms["update_ms"]}
            | {"target_ms": ms["target_ms"], "model_step_ms": ms.get("model_step_ms", "")}
        )
        model = f", model step {ms['model_step_ms']:6.1f} ms" if "model_step_ms" in ms else ""
        print(
            f"{task} n={n} {name:>13}: update {ms['update_ms']:7.1f} ms, "
            f"target {ms['target_ms']:6.1f} ms{model}",
            flush=True,
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--runs",
        nargs="+",
        type=parse_run,
        default=[("FetchReach", 3)],
        help="TASK:N pairs, N the steps of the multi-step agents (3 if left out)",
    )
    parser.add_argument("--agents", nargs="+", default=TD3_AGENTS, choices=TD3_AGENTS)
    parser.add_argument("--repeats", type=int, default=20, help="timed rounds, even")
    parser.add_argument("--threads", type=int, help="torch threads (1 on a shared machine)")
    parser.add_argument("--out", type=Path, default=Path("results/cost"))
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    rows = [row for task, n in args.runs for row in measure(task, n, args.agents, args.repeats)]
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cost.csv"
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {path} (medians of {args.repeats} interleaved rounds)")


if __name__ == "__main__":
    main()
