"""`gcrl-bench run`: from a command line to runs, checked and planned before the first one trains,
then trained, then reported."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from gcrl_bench.baselines.compiled import compiler_missing
from gcrl_bench.baselines.precision import PRECISIONS, cpu_has_bf16_units
from gcrl_bench.cli.common import (
    Verb,
    add_seed_options,
    chosen_seeds,
    declare,
    names,
    whole_number,
)
from gcrl_bench.cli.out_folder import check_out
from gcrl_bench.cli.report import add_reference_option, write_report
from gcrl_bench.envs import resolve_tasks
from gcrl_bench.run.budgets import BUDGETS
from gcrl_bench.run.plugins import (
    agent_class,
    agent_entry_points,
    check_agent_names,
    is_multi_step,
    resolve_agents,
)
from gcrl_bench.run.records import loaded_code, open_results
from gcrl_bench.run.specs import RunSpec

Settings = tuple[tuple[str, str], ...]


def run_command(args: argparse.Namespace) -> int:
    _check_backend(args)
    loaded_code()  # the commit the runs record: this checkout's now, as this process imports it
    specs = _specs(args)
    at_once = min(args.jobs, len(specs))
    on_this_machine = args.backend == "local" or not args.address
    if on_this_machine and (problem := _memory_problem(specs, at_once)):
        raise ValueError(problem)  # before the results folder is made
    root = _results_folder(args.out)
    _check_resumable(specs, root)
    # the schedule imports the runner, which needs the bench extra (filelock)
    from gcrl_bench.run.schedule import run_many, torch_threads_per_run

    threads = torch_threads_per_run(at_once, args.backend, args.cpus_per_run, args.overlap)
    if on_this_machine:
        _note_core_contention(at_once, threads, args.overlap)
    total_epochs, pace = _print_plan(args, specs, root, at_once, threads)
    from gcrl_bench.run.progress import ProgressDisplay  # imports rich, of the bench extra

    with ProgressDisplay(total_epochs, total_runs=len(specs), planned_pace=pace) as display:
        results = run_many(
            specs, root, args.jobs, display, args.backend, args.address, args.cpus_per_run
        )
    status = 0 if args.no_report else write_report(root, args.reference)
    failures = [r for r in results if isinstance(r, BaseException)]
    if failures:
        print(
            f"{len(failures)} of {len(specs)} runs failed, each with its error above; mend what "
            "it names, then rerun the command to retry them (their finished epochs are kept)"
        )
        return 1
    return status


def _check_backend(args: argparse.Namespace) -> None:
    """--backend and --address agree, and a Ray cluster named is there, before anything runs."""
    if args.address is not None and not args.address.strip():
        raise ValueError("--address is empty; give a Ray cluster's host:port, or 'auto'")
    if args.address and args.backend != "ray":
        raise ValueError(f"--address {args.address} joins a Ray cluster: add --backend ray")
    if args.backend == "ray":  # before the results folder is made
        # the executors import the runner, which needs the bench extra; ray itself waits there
        from gcrl_bench.run.executors import check_reachable, require_ray

        require_ray()
        if args.address:
            check_reachable(args.address)


def _specs(args: argparse.Namespace) -> list[RunSpec]:
    """One spec per (task, agent, seed), every one resolved: a bad setting fails here, before
    anything is written."""
    agents = names("--agent", resolve_agents(args.agent), "an agent, all, a,b,c or module:Class")
    tasks = names("--task", resolve_tasks(args.task), "a task, a suite, or a,b")
    seeds = chosen_seeds(args)
    settings_of = _settings_of_each(agents, parse_settings(args.set, args.steps))
    if args.compiled and (missing := compiler_missing()):
        raise ValueError(missing)
    if args.precision == "bf16" and not cpu_has_bf16_units():
        print(
            "note: this CPU has no bf16 matrix units (AVX512-BF16 or AMX); --precision bf16 "
            "runs, but slower than fp32"
        )
    specs = [
        RunSpec(
            agent=agent,
            task=task,
            seed=seed,
            budget=args.budget,
            settings=settings_of[agent],
            overlap=args.overlap,
            precision=args.precision,
            compiled=args.compiled,
        )
        for task in tasks
        for agent in agents
        for seed in seeds
    ]
    # reading what each spec resolved to resolves it: the check of every setting
    unused = {(s.task, key) for s in specs for key in s.resolved.unused_settings}
    for task, key in sorted(unused):
        print(
            f"note: --set {key} acts on continuous actions, and {task}'s are discrete: it keeps "
            "its default there"
        )
    return specs


def parse_settings(pairs: list[str], steps: int | None) -> Settings:
    """The --set pairs, with `--steps N` read as the setting n_steps=N it is."""
    settings: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = (part.strip() for part in pair.partition("="))
        if not sep or not key or not value:
            raise ValueError(f"--set takes key=value with both parts given, got {pair!r}")
        if key in settings:
            raise ValueError(
                f"--set {key} is given twice ({settings[key]!r} and {value!r}); give it once"
            )
        settings[key] = value
    if steps is not None and "n_steps" in settings:
        raise ValueError(
            f"--steps {steps} and --set n_steps={settings['n_steps']} both set n_steps; give "
            "one of them"
        )
    if steps is not None:
        settings["n_steps"] = str(steps)
    return tuple(settings.items())


def _settings_of_each(agents: list[str], settings: Settings) -> dict[str, Settings]:
    """The settings each agent runs with: n_steps goes to the multi-step agents only
    (`--agent her,mher --steps 5` runs her, and mher with n = 5), with a note naming the others."""
    one_step = [a for a in agents if not is_multi_step(agent_class(a))]
    n_steps = dict(settings).get("n_steps")
    if n_steps is None or not one_step:
        return dict.fromkeys(agents, settings)
    print(
        f"note: {', '.join(one_step)} has no n; n_steps={n_steps} (--steps) applies to the "
        "multi-step agents only"
    )
    without_n = tuple((k, v) for k, v in settings if k != "n_steps")
    return {a: without_n if a in one_step else settings for a in agents}


def _memory_problem(specs: list[RunSpec], at_once: int) -> str | None:
    """Replay buffers that cannot fit in this machine's memory, `at_once` runs at a time (a run
    would fail, or be killed, when its buffer filled, hours in)."""
    # the schedule imports the runner, which needs the bench extra (filelock)
    from gcrl_bench.run.schedule import replay_bytes

    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not on this system
        return None
    largest = max(specs, key=replay_bytes)
    need = replay_bytes(largest) * at_once
    if need <= memory:
        return None
    buffer_size = largest.resolved.config.buffer_size
    return (
        f"{'the replay buffer' if at_once == 1 else f'{at_once} replay buffers at once'} of "
        f"{largest.describe()} (buffer_size = {buffer_size:,} transitions) would take "
        f"{need / 2**30:,.1f} GiB, and this machine has {memory / 2**30:,.1f} GiB; give a smaller "
        "--set buffer_size" + (" or fewer --jobs" if at_once > 1 else "")
    )


def _results_folder(text: str) -> Path:
    out = check_out(text)
    try:
        return open_results(out)
    except OSError as error:
        raise ValueError(f"--out {text}: cannot make a results folder ({error})") from None


def _check_resumable(specs: list[RunSpec], root: Path) -> None:
    """Runs the results folder holds under another config: each would fail at its start, after
    the others had run for hours."""
    from gcrl_bench.run.progress import count  # imports rich, of the bench extra
    from gcrl_bench.run.runner import config_conflict  # needs the bench extra (filelock)

    conflicts = [problem for spec in specs if (problem := config_conflict(spec, root))]
    if conflicts:
        raise ValueError(
            "\n  ".join([f"{count(len(conflicts), 'run')} cannot resume:", *conflicts[:10]])
            + ("\n  ..." if len(conflicts) > 10 else "")
        )


def _note_core_contention(at_once: int, threads: int, overlap: bool) -> None:
    from gcrl_bench.run.progress import count  # imports rich, of the bench extra

    asked = at_once * (threads + overlap)
    if asked <= (cores := os.cpu_count() or 1):
        return
    one = at_once == 1
    effect = "its threads will contend for them" if one else "the runs will slow each other down"
    collector = " and a collector process" if overlap else ""
    print(
        f"note: {count(at_once, 'run')} at a time with {count(threads, 'torch thread')} "
        f"each{collector} need{'s' if one else ''} {asked} cores, and this machine has "
        f"{cores}; {effect}"
    )


def _print_plan(
    args: argparse.Namespace, specs: list[RunSpec], root: Path, at_once: int, threads: int
) -> tuple[int, float | None]:
    """Prints what will run and how long it may take; (the epochs in all, the planned seconds
    per epoch still to train)."""
    from gcrl_bench.run.progress import count, format_duration  # imports rich (bench extra)
    from gcrl_bench.run.schedule import epochs_done, estimate_seconds  # imports the runner

    total_epochs = sum(spec.resolved.budget.epochs for spec in specs)
    done = [epochs_done(spec, root) for spec in specs]
    seconds = sum(estimate_seconds(spec, k) for spec, k in zip(specs, done, strict=True))
    minutes = seconds / 60 / max(1, at_once)
    resumed = f" ({sum(done)} of {total_epochs} epochs done already)" if any(done) else ""
    duration = ("roughly " if minutes >= 1 else "") + format_duration(minutes * 60)
    collector = " and a collector process" if args.overlap else ""
    print(
        f"plan: {count(len(specs), 'run')} ({count(len({s.agent for s in specs}), 'agent')} x "
        f"{count(len({s.task for s in specs}), 'task')} x "
        f"{count(len({s.seed for s in specs}), 'seed')}), "
        f"budget {args.budget}, {count(at_once, 'job')} at a time, "
        f"{count(threads, 'torch thread')} each{collector}; "
        f"{duration} on a 2-core machine{resumed}; results in {root}"
    )
    to_train = total_epochs - sum(done)
    return total_epochs, (minutes * 60 / to_train if to_train else None)


def _check_names(args: argparse.Namespace) -> None:
    """The agent, task and reference names, checked before anything loads."""
    check_agent_names(args.agent)
    resolve_tasks(args.task)
    if args.reference is None:
        return
    # said now, not after the runs; plots imports matplotlib
    from gcrl_bench.report.plots import base_name

    run = [part.strip().replace(":", ".") for part in args.agent.split(",")]
    known = list(dict.fromkeys([*agent_entry_points(), *run]))
    if base_name(args.reference) not in known and args.reference not in run:
        raise ValueError(
            f"--reference {args.reference} is no agent of this run nor a built-in; give one "
            f"of {', '.join(known)}"
        )


def add_run_verb(verbs) -> None:
    run = verbs.add_parser(
        "run",
        help="train agents on tasks and write records and a report",
        description="Train agents on tasks, one run per (agent, task, seed), and write their\n"
        "records, logs and a report. Rerunning a command skips the finished runs and resumes\n"
        "an interrupted one from its last finished epoch.",
        epilog=_budget_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument(
        "--agent",
        default="her",
        help="an agent, 'all' (the built-in nine), a comma list, or module:Class for your own; "
        "`gcrl-bench list` names them (default: %(default)s)",
    )
    run.add_argument(
        "--task",
        default="quick",
        help="a task, a suite (suite: the study's eight; quick: FetchReach and SawyerReachXYZ; "
        "all; or a family: fetch, hand, sawyer, grid), or a comma list (default: %(default)s)",
    )
    add_seed_options(run, "5", "5, i.e. 111 to 555")
    run.add_argument(
        "--steps",
        type=whole_number,
        help="n, the window of the multi-step agents: --set n_steps=N (default: 3; the study "
        "used 3, 5, 7 on robotics, 3, 5, 10 on the grid); HER and WGCSL have no n",
    )
    run.add_argument(
        "--budget",
        default="quick",
        choices=("smoke", "quick", "paper"),
        help="how much each run trains and tests, below (default: %(default)s)",
    )
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override an agent setting (its defaults are the study's values) or a "
        "budget field such as epochs=20; repeatable",
    )
    run.add_argument(
        "--jobs",
        type=whole_number,
        default=1,
        help="runs at a time, one process each, the cores shared between them "
        "(default: %(default)s)",
    )
    _add_execution_options(run)
    run.add_argument(
        "--out",
        default="results",
        help="results folder: OUT/runs/TASK/LABEL/seedS/ holds each run's records, progress.csv "
        "and tensorboard/ (LABEL: the agent, its n and what sets the run apart, e.g. mher-n3, "
        "her,overlap); OUT/report.md the report (default: %(default)s)",
    )
    _add_backend_options(run)
    run.add_argument("--no-report", action="store_true", help="skip the report at the end")
    add_reference_option(run)
    declare(run, Verb(run_command, check_names=_check_names, resumable=True))


def _add_execution_options(run: argparse.ArgumentParser) -> None:
    run.add_argument(
        "--overlap",
        action="store_true",
        help="collect the next cycle's episodes in a second process while the agent trains on "
        "this one, with the actor as it stood a cycle earlier (a one-cycle policy lag; off in "
        "the study's protocol); deterministic per seed",
    )
    run.add_argument(
        "--precision",
        default="fp32",
        choices=PRECISIONS,
        help="the updates' precision: bf16 runs the networks' matrix products under bf16 "
        "autocast, with fp32 parameters, optimizer state, output layers, targets and losses; "
        "faster only on CPUs with bf16 units (AVX512-BF16, AMX) (default: %(default)s)",
    )
    run.add_argument(
        "--compile",
        dest="compiled",
        action="store_true",
        help="run the agents' MLPs through torch.compile (TorchInductor, which needs a C++ "
        "compiler): faster updates once the first cycles have waited tens of seconds for the "
        "compiler; numbers differ from eager ones in their last bits",
    )


def _add_backend_options(run: argparse.ArgumentParser) -> None:
    run.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray"),
        help="local processes, or Ray tasks (pip install -e '.[bench,ray]'); default: %(default)s",
    )
    run.add_argument(
        "--address",
        metavar="ADDR",
        help="with --backend ray: join this cluster (host:port or 'auto'); without it a Ray "
        "instance of --jobs x --cpus-per-run CPUs (one more per job with --overlap) starts here",
    )
    run.add_argument(
        "--cpus-per-run",
        type=whole_number,
        metavar="N",
        help="CPUs, and torch threads, of each run (default: cores / jobs, less one with "
        "--overlap, which leaves that core to the run's collector, at least 1; 1 with Ray, "
        "which gives an overlapping run one CPU more for its collector)",
    )


def _budget_help() -> str:
    """What each budget means, from the budget table itself."""
    lines = [
        "budgets (--budget): a run first plays the agent's random episodes (100; 500 for MMHER),",
        "then trains for EPOCHS epochs. An epoch is CYCLES cycles, each playing EPISODES training",
        "episodes and then taking UPDATES gradient steps (batch 1024); it ends with TEST greedy",
        "test episodes, which give its success rate and biases. --set FIELD=N overrides one.",
        "",
        "  budget   epochs  cycles  episodes  updates  test",
    ]
    for budget in BUDGETS.values():
        lines.append(
            f"  {budget.name:<7} {budget.epochs:>7} {budget.cycles_per_epoch or 'task':>7} "
            f"{budget.episodes_per_cycle:>9} {budget.batches_per_cycle:>8} "
            f"{budget.test_episodes:>5}"
        )
    lines += [
        "",
        "cycles 'task': the task's own, 50 on Fetch and Hand, 10 on Sawyer and grid. paper is the",
        "study's protocol (Table 1); quick learns FetchReach and SawyerReachXYZ in minutes; smoke",
        "(at most 2 random episodes) runs every step of a serial run but a resume in seconds, "
        "and learns nothing.",
    ]
    return "\n".join(lines)
