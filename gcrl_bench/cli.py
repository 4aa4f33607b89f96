"""The `gcrl-bench` command line."""

from __future__ import annotations

import argparse
import sys


def _list(args: argparse.Namespace) -> int:
    from gcrl_bench import envs

    header = f"{'task':<30} {'family':<7} {'obs':>4} {'goal':>4} {'action':>12} {'T':>4} {'gamma':>7}"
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
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcrl-bench",
        description="Benchmark suite for multi-step off-policy goal-conditioned RL.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="COMMAND")
    verbs.add_parser("list", help="list the tasks and suites").set_defaults(handler=_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except KeyError as error:  # unknown names: the message lists the valid ones
        print(f"gcrl-bench: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
