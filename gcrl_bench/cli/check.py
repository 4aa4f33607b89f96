"""`gcrl-bench check`: whether an agent's runs repeat under their seed and resume exactly."""

from __future__ import annotations

import argparse

from gcrl_bench.cli.common import Verb, declare, names
from gcrl_bench.envs import resolve_tasks
from gcrl_bench.run.plugins import agent_class, check_agent_names
from gcrl_bench.run.specs import check_seed


def add_check_verb(verbs) -> None:
    check = verbs.add_parser(
        "check",
        help="check in a minute that an agent's runs repeat under their seed and resume exactly",
        description="Train smoke runs of an agent in a temporary folder: twice under one seed,\n"
        "which must give the same epoch records, and once stopped after its first epoch and\n"
        "resumed from its checkpoint, which must give them too; and the same states in their\n"
        "episodes. Exit 1 if a check fails.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    check.add_argument("agent", help="a built-in or plug-in agent's name, or module:Class")
    check.add_argument(
        "--task",
        default="FetchReach,GridEmpty25",
        help="a task, a suite or a comma list (default: %(default)s, continuous and discrete)",
    )
    check.add_argument(
        "--seed", type=int, default=111, help="the runs' seed (default: %(default)s)"
    )
    declare(check, Verb(check_repeats, check_names=_check_names))


def _check_names(args: argparse.Namespace) -> None:
    check_agent_names(args.agent)
    resolve_tasks(args.task)


def check_repeats(args: argparse.Namespace) -> int:
    # the runner, and the trainer with it, imports torch and the bench extra
    from gcrl_bench.run.check import check_agent

    if not args.agent.strip():
        raise ValueError("the agent is empty; give one agent's name, or module:Class")
    if "," in args.agent:
        raise ValueError(f"check takes one agent, got {args.agent!r}; check each in turn")
    agent_class(args.agent)  # an unknown or broken agent fails here, in one line
    tasks = names("--task", resolve_tasks(args.task), "a task, a suite, or a,b")
    failed = 0
    for finding in check_agent(args.agent, tuple(tasks), check_seed(args.seed)):
        print(f"check {args.agent} on {finding}", flush=True)
        failed += finding.problem is not None
    print("all checks passed" if not failed else f"{failed} check(s) failed")
    return 1 if failed else 0
