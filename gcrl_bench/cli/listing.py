"""`gcrl-bench list`: the tasks, suites and agents (the one verb without the bench extra)."""

from __future__ import annotations

import argparse

from gcrl_bench import envs
from gcrl_bench.cli.common import INSTALL_BENCH, Verb, bench_missing, declare
from gcrl_bench.run.plugins import builtin_entry_points, describe, plugin_agents


def add_list_verb(verbs) -> None:
    listing = verbs.add_parser("list", help="list the tasks, suites and agents")
    declare(listing, Verb(list_everything, needs_bench=False, loads_torch=False))


def list_everything(args: argparse.Namespace) -> int:
    _list_tasks()
    if missing := bench_missing():  # an environments-only install
        print(f"\nagents: need the bench extra ({', '.join(missing)} missing); {INSTALL_BENCH}")
        return 0
    _list_agents()
    return 0


def _list_tasks() -> None:
    header = (
        f"{'task':<30} {'family':<7} {'obs':>4} {'goal':>4} {'action':>12} {'T':>4} {'gamma':>7}"
    )
    print(header)
    print("-" * len(header))
    for spec in envs.TASKS:
        action = f"Discrete({spec.action_dim})" if spec.discrete else f"Box({spec.action_dim})"
        print(
            f"{spec.name:<30} {spec.family:<7} {spec.obs_dim:>4} {spec.goal_dim:>4} "
            f"{action:>12} {spec.horizon:>4} {spec.gamma:>7.4f}"
        )
    print("\nsuites:")
    for suite, names in envs.suites().items():
        print(f"  {suite:<7} {', '.join(names)}")


def _list_agents() -> None:
    print("\nagents (--agent NAME):")
    for name, entry in builtin_entry_points().items():
        print(f"  {name:<13} {describe(entry)}")
    plugins = plugin_agents()
    print("plug-in agents:" + ("" if plugins else " none installed"))
    for name, entry in plugins.items():
        print(f"  {name:<13} {describe(entry) or '(no docstring)'} ({entry.value})")
