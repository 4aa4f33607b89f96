"""The `gcrl-bench` command line."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path


def _list(args: argparse.Namespace) -> int:
    from gcrl_bench import envs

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
    try:
        from gcrl_bench.agents import builtin_agents, plugin_agents

        print(f"\nagents: {', '.join(builtin_agents())}")
    except ImportError:  # an environments-only install has no torch
        print("\nagents: install the 'bench' extra to run agents")
        return 0
    plugins = [f"{name} ({entry.value})" for name, entry in plugin_agents().items()]
    print(f"plug-in agents: {', '.join(plugins) or 'none installed'}")
    return 0


def _settings(pairs: list[str]) -> tuple[tuple[str, str], ...]:
    settings = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--set takes key=value, got {pair!r}")
        settings.append((key.strip(), value.strip()))
    return tuple(settings)


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"takes a whole number of at least 1, got {text!r}")
    return int(text)


def _run(args: argparse.Namespace) -> int:
    from gcrl_bench.agents import resolve_agents
    from gcrl_bench.envs import resolve_tasks
    from gcrl_bench.progress import ProgressDisplay
    from gcrl_bench.records import open_results
    from gcrl_bench.runner import RunSpec, epochs_done, estimate_seconds, parse_seeds, run_many

    if args.address and args.backend != "ray":
        raise ValueError(f"--address {args.address} joins a Ray cluster: add --backend ray")
    if args.backend == "ray":
        from gcrl_bench.executors import require_ray

        require_ray()  # before the results folder is made
    seeds = [args.seed] if args.seed is not None else parse_seeds(args.seeds)
    settings = _settings(args.set)
    specs = [
        RunSpec(agent, task, seed, args.budget, args.steps, settings)
        for task in resolve_tasks(args.task)
        for agent in resolve_agents(args.agent)
        for seed in seeds
    ]
    for spec in specs[:1]:
        spec.resolve()  # bad --set keys fail before anything starts
    root = open_results(Path(args.out))
    total_epochs = sum(spec.resolve()[0].epochs for spec in specs)
    done = [epochs_done(spec, root) for spec in specs]
    seconds = sum(estimate_seconds(spec, k) for spec, k in zip(specs, done, strict=True))
    minutes = seconds / 60 / max(1, min(args.jobs, len(specs)))
    resumed = f" ({sum(done)} of {total_epochs} epochs done already)" if any(done) else ""
    print(
        f"plan: {len(specs)} runs ({len({s.agent for s in specs})} agents x "
        f"{len({s.task for s in specs})} tasks x {len(seeds)} seeds), budget {args.budget}, "
        f"{args.jobs} job(s) in parallel; roughly {minutes:.0f} min on a 2-core machine"
        f"{resumed}; results in {root}"
    )
    with ProgressDisplay(total_epochs) as display:
        results = run_many(
            specs, root, args.jobs, display, args.backend, args.address, args.cpus_per_run
        )
    failures = [r for r in results if isinstance(r, BaseException)]
    if not args.no_report:
        from gcrl_bench.report import write_report

        print(f"report: {write_report(root)}")
    if failures:
        print(f"{len(failures)} of {len(specs)} runs failed; rerun the command to retry them")
        return 1
    return 0


def _report(args: argparse.Namespace) -> int:
    from gcrl_bench.report import write_report

    print(f"report: {write_report(Path(args.results))}")
    return 0


def _authors(values: list[str]) -> list[str]:
    return [name.strip() for value in values for name in value.split(",") if name.strip()]


def _print_problems(where: str, problems: list) -> None:
    print(f"{where}: {len(problems)} problem(s)")
    for problem in problems:
        print(f"  {problem}")


def _submit(args: argparse.Namespace) -> int:
    from gcrl_bench.records import write_json
    from gcrl_bench.submission import bundle, validate

    document, left_out = bundle(
        Path(args.results), args.name, args.agent, _authors(args.authors), args.link or "",
        args.description or "",
    )  # fmt: skip
    out = Path(args.out or f"leaderboard/submissions/{args.name}.json")
    write_json(out, document)
    print(f"submission: {out} ({len(document['runs'])} runs of {document['label']})")
    if left_out:
        print(f"left out, unfinished: {', '.join(left_out)}")
    problems = validate(document)
    if problems:
        _print_problems(f"{out} is not (yet) a valid leaderboard submission", problems)
        return 1
    print(f"{out}: valid; add it to leaderboard/submissions/ in a pull request")
    return 0


def _leaderboard_validate(args: argparse.Namespace) -> int:
    from gcrl_bench.submission import SubmissionError, read_submission, summary, validate

    invalid = 0
    for file in args.files:
        try:
            document = read_submission(Path(file))
        except SubmissionError as error:
            print(error)
            invalid += 1
            continue
        problems = validate(document)
        if problems:
            _print_problems(file, problems)
            invalid += 1
        else:
            print(f"{file}: valid, {summary(document)}")
    return 1 if invalid else 0


def _leaderboard_build(args: argparse.Namespace) -> int:
    from gcrl_bench.leaderboard import build

    for path in build(Path(args.dir), reps=args.reps):
        print(f"wrote {path}")
    return 0


def _add_leaderboard_verbs(verbs) -> None:
    submit = verbs.add_parser("submit", help="bundle one agent's runs into a submission file")
    submit.add_argument("results", help="a results folder written by gcrl-bench run")
    submit.add_argument("--name", required=True, help="the agent's name on the leaderboard")
    submit.add_argument("--out", help="the file (default leaderboard/submissions/NAME.json)")
    submit.add_argument("--agent", metavar="LABEL", help="which agent label to bundle, if several")
    submit.add_argument("--authors", action="append", default=[], help="comma-separated names")
    submit.add_argument("--link", help="the paper or the code (http or https)")
    submit.add_argument("--description", help="a sentence or two about the agent")
    submit.set_defaults(handler=_submit)

    board = verbs.add_parser("leaderboard", help="validate submissions, build the leaderboard")
    actions = board.add_subparsers(dest="action", required=True, metavar="ACTION")
    check = actions.add_parser("validate", help="check submission files; exit 1 if any is invalid")
    check.add_argument("files", nargs="+", metavar="FILE")
    check.set_defaults(handler=_leaderboard_validate)
    build = actions.add_parser("build", help="README.md, index.html, plots from submissions/")
    build.add_argument("--dir", default="leaderboard", help="the folder holding submissions/")
    build.add_argument("--reps", type=int, default=2000, help="bootstrap resamples per interval")
    build.set_defaults(handler=_leaderboard_build)


def _add_backend_options(run) -> None:
    run.add_argument(
        "--backend", default="local", choices=("local", "ray"),
        help="local processes, or Ray tasks (pip install -e '.[bench,ray]')",
    )  # fmt: skip
    run.add_argument(
        "--address", metavar="ADDR",
        help="with --backend ray: join this cluster (host:port or 'auto'); without it a Ray "
        "instance of --jobs x --cpus-per-run CPUs starts here",
    )  # fmt: skip
    run.add_argument(
        "--cpus-per-run", type=_positive, metavar="N",
        help="CPUs, and torch threads, of each run (default: cores / jobs; 1 with Ray)",
    )  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcrl-bench",
        description="Benchmark suite for multi-step off-policy goal-conditioned RL.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="COMMAND")
    verbs.add_parser("list", help="list the tasks, suites and agents").set_defaults(handler=_list)

    run = verbs.add_parser("run", help="train agents on tasks and write records and a report")
    run.add_argument("--agent", default="her", help="an agent, 'all', a,b,c, or module:Class")
    run.add_argument(
        "--task", default="quick", help="a task, a suite (suite, quick, <family>), or a,b"
    )
    seeds = run.add_mutually_exclusive_group()
    seeds.add_argument(
        "--seeds", default="5", help="a count of study seeds (111, 222, ...) or a list"
    )
    seeds.add_argument("--seed", type=int, help="one seed")
    run.add_argument("--steps", type=int, help="n, the window of the multi-step agents")
    run.add_argument("--budget", default="quick", choices=("smoke", "quick", "paper"))
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override an agent setting or a budget field (repeatable)")  # fmt: skip
    run.add_argument("--jobs", type=int, default=1, help="runs in parallel, one process each")
    run.add_argument("--out", default="results", help="results folder")
    _add_backend_options(run)
    run.add_argument("--no-report", action="store_true", help="skip the report at the end")
    run.set_defaults(handler=_run)

    report = verbs.add_parser("report", help="tables and plots from a results folder")
    report.add_argument("results", help="a results folder written by gcrl-bench run")
    report.set_defaults(handler=_report)
    _add_leaderboard_verbs(verbs)
    return parser


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt  # a SIGTERM stops a run as Ctrl-C does, workers included


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)
    from gcrl_bench.agents import PluginError
    from gcrl_bench.records import RecordError

    try:
        return args.handler(args)
    except (KeyError, ValueError, RecordError, PluginError) as error:  # names, settings, records
        print(f"gcrl-bench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # every finished epoch is on disk already
        print("gcrl-bench: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
