"""The `gcrl-bench` command line."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import inspect
import os
import re
import select
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from gcrl_bench import __version__
from gcrl_bench.baselines.compiled import compiler_missing
from gcrl_bench.baselines.precision import PRECISIONS, cpu_has_bf16_units

# what the `bench` extra installs, by import name: every command but `list` needs it
BENCH_MODULES = ("torch", "rliable", "pandas", "matplotlib", "rich", "jsonschema", "filelock")
INSTALL_BENCH = (
    "install it with pip install 'gcrl-bench[bench]' (in a checkout of the repository: pip "
    "install -e '.[bench]'); adding --extra-index-url https://download.pytorch.org/whl/cpu "
    "fetches PyTorch's CPU build, which is enough"
)


def bench_missing() -> list[str]:
    """The modules of the bench extra that are not installed."""
    return [name for name in BENCH_MODULES if importlib.util.find_spec(name) is None]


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
    if missing := bench_missing():  # an environments-only install
        print(f"\nagents: need the bench extra ({', '.join(missing)} missing); {INSTALL_BENCH}")
        return 0
    from gcrl_bench.run.plugins import builtin_entry_points, describe, plugin_agents

    print("\nagents (--agent NAME):")
    for name, entry in builtin_entry_points().items():
        print(f"  {name:<13} {describe(entry)}")
    plugins = plugin_agents()
    print("plug-in agents:" + ("" if plugins else " none installed"))
    for name, entry in plugins.items():
        print(f"  {name:<13} {describe(entry) or '(no docstring)'} ({entry.value})")
    return 0


def _settings(pairs: list[str]) -> tuple[tuple[str, str], ...]:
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
    return tuple(settings.items())


def _items(text: str) -> list[str]:
    """The items of a comma list, as `run` reads its lists: `111,` and `111, 222` are lists."""
    return [item.strip() for item in text.split(",") if item.strip()]


def _names(option: str, names: list[str], valid: str) -> list[str]:
    if not names:
        raise ValueError(f"{option} names nothing; give {valid}")
    return names


def _check_out(text: str) -> Path:
    """The --out folder, if gcrl-bench may write there: new, empty, or a results folder."""
    from gcrl_bench.run.records import FORMAT, MARKER, run_folders

    if not text.strip():
        raise ValueError("--out is empty; give the results folder, such as --out results")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {text}: a file, not a folder; give a results folder")
    if out.is_dir():
        # the marker's temp file: another command is writing the marker this moment
        others = sorted(
            p.name
            for p in out.iterdir()
            if p.name not in (MARKER, "runs") and not p.name.startswith(f".{MARKER}.")
        )
        if not (out / MARKER).exists() and others and run_folders(out):  # a report beside runs
            raise ValueError(
                f"--out {text}: holds gcrl-bench runs, but not their marker {MARKER}; if it is a "
                f'results folder, write {{"format": {FORMAT}}} into {out / MARKER} to go on with it'
            )
        if not (out / MARKER).exists() and others:
            raise ValueError(
                f"--out {text}: a folder holding other files ({', '.join(others[:3])}), not a "
                "results folder; give a new or empty folder, or the --out of an earlier run"
            )
        if not (out / MARKER).exists() and (foreign := _foreign_runs(out / "runs")):
            raise ValueError(
                f"--out {text}: its runs/ holds {', '.join(foreign[:3])}, which are no tasks' "
                "runs (runs/TASK/AGENT/seedN), so it is no results folder; give a new or empty "
                "folder, or the --out of an earlier run"
            )
        place = out
    else:
        place = _nearest_folder(out)
    if not os.access(place, os.W_OK | os.X_OK):
        raise ValueError(f"--out {text}: {place} is not writable; give a folder you can write to")
    return out


def _foreign_runs(runs: Path) -> list[str]:
    """What runs/ holds other than task folders (another tool's runs/, a TensorBoard log's)."""
    from gcrl_bench.envs import TASKS

    if not runs.is_dir():
        return []
    tasks = {spec.name for spec in TASKS}
    return sorted(p.name for p in runs.iterdir() if not (p.is_dir() and p.name in tasks))


def _nearest_folder(out: Path) -> Path:
    """The closest existing folder above --out, where its missing folders would be made."""
    place = next(p for p in out.absolute().parents if p.exists())
    if not place.is_dir():
        raise ValueError(f"--out {out}: {place} is a file, so no folder can be made there")
    return place


def _run(args: argparse.Namespace) -> int:
    from gcrl_bench.envs import resolve_tasks
    from gcrl_bench.run.plugins import resolve_agents
    from gcrl_bench.run.progress import ProgressDisplay, count, format_duration
    from gcrl_bench.run.records import loaded_code, open_results
    from gcrl_bench.run.runner import config_conflict
    from gcrl_bench.run.schedule import (
        epochs_done,
        estimate_seconds,
        run_many,
        torch_threads_per_run,
    )
    from gcrl_bench.run.specs import RunSpec, check_seed, parse_seeds, resolved_config

    if args.address is not None and not args.address.strip():
        raise ValueError("--address is empty; give a Ray cluster's host:port, or 'auto'")
    if args.address and args.backend != "ray":
        raise ValueError(f"--address {args.address} joins a Ray cluster: add --backend ray")
    if args.backend == "ray":  # before the results folder is made
        from gcrl_bench.run.executors import check_reachable, require_ray

        require_ray()
        if args.address:
            check_reachable(args.address)
    loaded_code()  # the commit the runs record: this checkout's now, as this process imports it
    agents = _names("--agent", resolve_agents(args.agent), "an agent, all, a,b,c or module:Class")
    tasks = _names("--task", resolve_tasks(args.task), "a task, a suite, or a,b")
    seeds = [check_seed(args.seed)] if args.seed is not None else parse_seeds(args.seeds)
    settings = _settings(args.set)
    if args.steps is not None and "n_steps" in dict(settings):
        raise ValueError(
            f"--steps {args.steps} and --set n_steps={dict(settings)['n_steps']} both set n; "
            "give one of them"
        )
    if args.steps is not None:
        from gcrl_bench.run.plugins import agent_class, is_multi_step

        one_step = [a for a in agents if not is_multi_step(agent_class(a))]
        if one_step:
            print(
                f"note: {', '.join(one_step)} has no n; --steps {args.steps} applies to the "
                "multi-step agents only"
            )
    if args.compiled and (missing := compiler_missing()):
        raise ValueError(missing)
    if args.precision == "bf16" and not cpu_has_bf16_units():
        print(
            "note: this CPU has no bf16 matrix units (AVX512-BF16 or AMX); --precision bf16 "
            "runs, but slower than fp32"
        )
    specs = [
        RunSpec(
            agent,
            task,
            seed,
            args.budget,
            args.steps,
            settings,
            args.overlap,
            args.precision,
            args.compiled,
        )
        for task in tasks
        for agent in agents
        for seed in seeds
    ]
    for spec in specs:
        resolved_config(spec)  # every bad setting fails before anything is written
    unused = {(s.task, key) for s in specs for key in s.unused_settings()}
    for task, key in sorted(unused):
        print(
            f"note: --set {key} acts on continuous actions, and {task}'s are discrete: it keeps "
            "its default there"
        )
    at_once = min(args.jobs, len(specs))
    on_this_machine = args.backend == "local" or not args.address
    if on_this_machine and (problem := _memory_problem(specs, at_once)):
        raise ValueError(problem)  # before the results folder is made
    out = _check_out(args.out)
    try:
        root = open_results(out)
    except OSError as error:
        raise ValueError(f"--out {args.out}: cannot make a results folder ({error})") from None
    conflicts = [problem for spec in specs if (problem := config_conflict(spec, root))]
    if conflicts:  # each would fail at its start, after the others had run for hours
        raise ValueError(
            "\n  ".join([f"{count(len(conflicts), 'run')} cannot resume:", *conflicts[:10]])
            + ("\n  ..." if len(conflicts) > 10 else "")
        )
    threads = torch_threads_per_run(at_once, args.backend, args.cpus_per_run, args.overlap)
    collector = " and a collector process" if args.overlap else ""
    asked = at_once * (threads + args.overlap)
    if on_this_machine and asked > (cores := os.cpu_count() or 1):
        one = at_once == 1
        effect = (
            "its threads will contend for them" if one else "the runs will slow each other down"
        )
        print(
            f"note: {count(at_once, 'run')} at a time with {count(threads, 'torch thread')} "
            f"each{collector} need{'s' if one else ''} {asked} cores, and this machine has "
            f"{cores}; {effect}"
        )
    total_epochs = sum(spec.resolve()[0].epochs for spec in specs)
    done = [epochs_done(spec, root) for spec in specs]
    seconds = sum(estimate_seconds(spec, k) for spec, k in zip(specs, done, strict=True))
    minutes = seconds / 60 / max(1, at_once)
    resumed = f" ({sum(done)} of {total_epochs} epochs done already)" if any(done) else ""
    duration = ("roughly " if minutes >= 1 else "") + format_duration(minutes * 60)
    print(
        f"plan: {count(len(specs), 'run')} ({count(len({s.agent for s in specs}), 'agent')} x "
        f"{count(len({s.task for s in specs}), 'task')} x {count(len(seeds), 'seed')}), "
        f"budget {args.budget}, {count(at_once, 'job')} at a time, "
        f"{count(threads, 'torch thread')} each{collector}; "
        f"{duration} on a 2-core machine{resumed}; results in {root}"
    )
    to_train = total_epochs - sum(done)
    pace = minutes * 60 / to_train if to_train else None  # the plan's seconds per epoch
    with ProgressDisplay(total_epochs, total_runs=len(specs), planned_pace=pace) as display:
        results = run_many(
            specs, root, args.jobs, display, args.backend, args.address, args.cpus_per_run
        )
    failures = [r for r in results if isinstance(r, BaseException)]
    status = 0 if args.no_report else _write_report(root, args.reference)
    if failures:
        print(
            f"{len(failures)} of {len(specs)} runs failed, each with its error above; mend what "
            "it names, then rerun the command to retry them (their finished epochs are kept)"
        )
        return 1
    return status


def _memory_problem(specs: list, at_once: int) -> str | None:
    """Replay buffers that cannot fit in this machine's memory, `at_once` runs at a time (a run
    would fail, or be killed, when its buffer filled, hours in)."""
    from gcrl_bench.run.schedule import replay_bytes

    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not on this system
        return None
    largest = max(specs, key=replay_bytes)
    need = replay_bytes(largest) * at_once
    if need <= memory:
        return None
    buffer_size = largest.resolve()[1].buffer_size
    return (
        f"{'the replay buffer' if at_once == 1 else f'{at_once} replay buffers at once'} of "
        f"{largest.describe()} (buffer_size = {buffer_size:,} transitions) would take "
        f"{need / 2**30:,.1f} GiB, and this machine has {memory / 2**30:,.1f} GiB; give a smaller "
        "--set buffer_size" + (" or fewer --jobs" if at_once > 1 else "")
    )


def _write_report(root: Path, reference: str | None = None) -> int:
    """Writes the report; 1 if runs with bad records were left out of it (listed)."""
    from gcrl_bench.board.leaderboard import reference_runs
    from gcrl_bench.report.document import load_results, render_report
    from gcrl_bench.run.records import stray_folders

    results = load_results(root)
    print(f"report: {render_report(results, reference=reference, board=reference_runs)}")
    for stray in stray_folders(root):
        print(f"left out, not a run folder (runs/TASK/AGENT/seedN): {stray}")
    for bad in results.bad:
        print(f"left out, bad records: {bad.task} {bad.agent} seed {bad.seed}: {bad.problem}")
    return 1 if results.bad else 0


def _report(args: argparse.Namespace) -> int:
    advice = "give the --out folder of a gcrl-bench run"
    if not args.results.strip():
        raise ValueError(f"the results folder is empty; {advice}")
    if not Path(args.results).exists():
        raise ValueError(f"{args.results} does not exist; {advice}")
    return _write_report(Path(args.results), args.reference)


def _check(args: argparse.Namespace) -> int:
    from gcrl_bench.envs import resolve_tasks
    from gcrl_bench.run.check import check_agent
    from gcrl_bench.run.plugins import agent_class
    from gcrl_bench.run.specs import check_seed

    if not args.agent.strip():
        raise ValueError("the agent is empty; give one agent's name, or module:Class")
    if "," in args.agent:
        raise ValueError(f"check takes one agent, got {args.agent!r}; check each in turn")
    agent_class(args.agent)  # an unknown or broken agent fails here, in one line
    tasks = _names("--task", resolve_tasks(args.task), "a task, a suite, or a,b")
    failed = 0
    for finding in check_agent(args.agent, tuple(tasks), check_seed(args.seed)):
        print(f"check {args.agent} on {finding}", flush=True)
        failed += finding.problem is not None
    print("all checks passed" if not failed else f"{failed} check(s) failed")
    return 1 if failed else 0


def _authors(values: list[str]) -> list[str]:
    return [name for value in values for name in _items(value)]


def _print_problems(where: str, problems: list) -> None:
    from gcrl_bench.board.validation import grouped

    lines = grouped(problems)
    print(f"{where}: {len(problems)} problem(s)")
    for line in lines:
        print(f"  {line}")


def _checkout_board() -> Path | None:
    """The leaderboard folder of the checkout gcrl-bench runs from; None for an installed wheel."""
    from gcrl_bench.run.records import CHECKOUT

    folder = CHECKOUT / "leaderboard"
    return folder if (folder / "submissions").is_dir() else None


def _submit(args: argparse.Namespace) -> int:
    from gcrl_bench.board.submission import bundle
    from gcrl_bench.board.validation import validate
    from gcrl_bench.run.records import write_json
    from gcrl_bench.run.tracks import LISTED, get_track

    track = get_track(args.track)
    authors = _authors(args.authors)
    if not authors:
        given = ", ".join(map(repr, args.authors))
        raise ValueError(f"--authors {given} names nobody; give comma-separated names")
    if not (args.description or "").strip():
        raise ValueError("--description is blank; give a sentence or two about the agent")
    if not args.link.strip():
        raise ValueError(
            "--link is blank; give the paper or the code, e.g. https://arxiv.org/abs/..."
        )
    if args.out is None:
        board = _checkout_board()
        if board is None:
            raise ValueError(
                "--out is needed: this gcrl-bench is not a repository checkout, so it has no "
                "leaderboard/submissions/ folder to write into"
            )
        out = board / "submissions" / track.name / f"{args.name}.json"
    else:
        out = Path(args.out)
    if out.is_dir():
        raise ValueError(f"--out {out} is a folder; give the file to write, e.g. {out}/NAME.json")
    if out.exists() and not out.is_file():  # --force would rename a file over a device or a pipe
        raise ValueError(f"--out {out} exists and is not a file; give a file to write")
    if out.resolve().is_relative_to(Path(args.results).resolve()):  # --force would replace a record
        raise ValueError(
            f"--out {out} is inside the results folder {args.results}, whose records it bundles; "
            "write the submission elsewhere"
        )
    if out.exists() and not args.force:
        raise ValueError(f"--out {out} exists; pass --force to replace it")
    _nearest_folder(out)
    document, left_out = bundle(
        Path(args.results),
        args.name,
        track,
        args.agent,
        authors,
        args.link or "",
        args.description,
    )
    if left_out:
        print(f"left out: {', '.join(left_out)}")
    problems = validate(document)
    if problems:
        _print_problems(
            f"not written: the runs of {document['label']} are not a valid "
            f"submission to track {track.name}",
            problems,
        )
        return 1
    write_json(out, document)
    listed = track.name in LISTED
    print(
        f"submission: {out} ({len(document['runs'])} runs of {document['label']}), valid; "
        + (
            "rebuild the board (gcrl-bench leaderboard build) and open a pull request with both"
            if listed
            else f"track {track.name} is for trying the tools: the public board takes "
            f"{', '.join(LISTED[:-1])} and {LISTED[-1]}"
        )
    )
    return 0


def _leaderboard_validate(args: argparse.Namespace) -> int:
    from gcrl_bench.board.submission import SubmissionError, read_submission, summary
    from gcrl_bench.board.validation import validate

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
    from gcrl_bench.board.leaderboard import build

    if not args.dir.strip():
        raise ValueError("--dir is empty; give the leaderboard folder (leaderboard/)")
    for path in build(Path(args.dir), reps=args.reps):
        print(f"wrote {path}")
    return 0


def _leaderboard_verify(args: argparse.Namespace) -> int:
    from gcrl_bench.baselines.threads import cpu
    from gcrl_bench.board.submission import SubmissionError, load_submission
    from gcrl_bench.board.validation import validate
    from gcrl_bench.board.verify import (
        CHECKS,
        agent_code_notes,
        code_notes,
        cpu_notes,
        mode_for,
        resume_notes,
        select_runs,
        settings_problems,
        verification_record,
        verify,
        version_notes,
        with_earlier_runs,
    )
    from gcrl_bench.run.plugins import agent_class, agent_source, is_builtin_name
    from gcrl_bench.run.records import loaded_code, versions, write_json

    try:
        document, sha256 = load_submission(Path(args.file))
    except SubmissionError as error:
        raise ValueError(str(error)) from None
    problems = validate(document)
    if problems:
        _print_problems(f"{args.file} is not a valid submission; not replayed", problems)
        return 1
    if not is_builtin_name(document["agent"]) and not args.trust_code:  # before any import
        print(
            f"{args.file}: its agent {document['agent']!r} is a plug-in, and replaying it "
            "imports that code and runs it as you; read it first, then rerun with --trust-code"
        )
        return 1
    if problems := settings_problems(document):
        print(f"{args.file}: its runs are no one config of {document['agent']}; not replayed:")
        print("\n".join(f"  {problem}" for problem in problems))
        print("a submission is one config of its agent: submit each under a name of its own")
        return 1
    seeds = None if args.seeds is None else [_seed(text) for text in _items(args.seeds)]
    if seeds is not None and not seeds:
        raise ValueError(f"--seeds {args.seeds!r} names no seed; give seeds such as 111,222")
    if seeds is not None and len(set(seeds)) < len(seeds):
        raise ValueError(f"--seeds {args.seeds!r} names a seed twice; give each once")
    tasks = None if args.tasks is None else _items(args.tasks)
    if tasks is not None and not tasks:
        raise ValueError(f"--tasks {args.tasks!r} names no task; give tasks such as FetchReach")
    if args.record and not (Path(args.dir) / "submissions").is_dir():  # before the replays
        raise ValueError(
            f"--dir {args.dir} is not a leaderboard folder (it has no submissions/ folder); give "
            "the leaderboard folder that --record writes verified/ into"
        )

    def show(replay) -> None:
        run, check = f"{replay.task} seed {replay.seed}", f"{replay.check} check"
        if replay.matches:
            print(f"{run}: {replay.epochs} epoch(s) match ({check}: {CHECKS[replay.check]})")
        elif replay.check == "exact":
            print(
                f"{run}: MISMATCH in epoch {replay.epochs}, {len(replay.differences)} value(s) "
                f"differ ({check}); its replay stops there"
            )
        else:
            print(
                f"{run}: MISMATCH over {replay.epochs} epoch(s), {len(replay.differences)} "
                f"value(s) beyond the tolerances ({check})"
            )
        for difference in replay.differences[:5]:
            print(f"  {difference}")
        sys.stdout.flush()

    def show_epoch(task: str, seed: int, epoch: int) -> None:
        print(f"{task} seed {seed}: epoch {epoch} of {epochs} replayed", flush=True)

    here = cpu()
    mode = (lambda run: mode_for(run, here)) if args.check == "auto" else (lambda run: args.check)

    chosen = select_runs(document, seeds, tasks)
    epochs = min(args.epochs, max(len(run["epoch_records"]) for run in chosen))
    print(
        f"replaying {len(chosen)} run(s) of {document['name']} ({document['agent']}) for "
        f"{epochs} epoch(s) each"
        + (f", all they have (--epochs {args.epochs})" if epochs < args.epochs else "")
        + (f", {min(args.jobs, len(chosen))} at a time" if args.jobs > 1 else "")
    )
    notes = cpu_notes(chosen, cpu()) + version_notes(chosen, versions())
    notes += code_notes(chosen, loaded_code())
    plugin = agent_source(agent_class(document["agent"]))
    if plugin:
        where = inspect.getsourcefile(agent_class(document["agent"])) or "no file"
        print(f"running plug-in code: {plugin['agent']} from {where}")
    notes += agent_code_notes(chosen, plugin)
    for note in notes + resume_notes(chosen):
        print(f"note: {note}")
    replays = verify(document, args.epochs, seeds, tasks, show, args.jobs, show_epoch, mode)
    matched = sum(r.matches for r in replays)
    checks = sorted({r.check for r in replays})
    print(f"{matched} of {len(replays)} runs match ({', '.join(checks)} check)")
    if matched < len(replays):
        print(
            "a mismatch means other code, config or seed than the submission says, or other "
            "library versions or another CPU than its runs recorded (see its runs' versions "
            "and cpu)"
        )
    if args.record and matched == len(replays):
        if _changed_since(args.file, sha256):  # the record would vouch for what was not replayed
            print(f"{args.file} changed while it was replayed; not recorded: verify it again")
            return 1
        path = Path(args.dir) / "verified" / document["track"] / f"{document['name']}.json"
        record = verification_record(sha256, document, replays)
        record, kept = with_earlier_runs(record, _earlier_record(path), document)
        write_json(path, record)
        also = f", with {kept} run(s) its earlier record replayed on this setup" if kept else ""
        print(f"recorded: {path}{also}")
    return 0 if matched == len(replays) else 1


def _earlier_record(path: Path) -> Any:
    """The verification record at `path`, None if there is none or it is unreadable (replaced)."""
    from gcrl_bench.run.records import RecordError, read_json

    try:
        return read_json(path)
    except RecordError:
        return None


def _changed_since(file: str, sha256: str) -> bool:
    from gcrl_bench.board.verify import digest

    try:
        return digest(Path(file)) != sha256
    except OSError:  # deleted or moved: not what was read
        return True


def _leaderboard_tracks(args: argparse.Namespace) -> int:
    from gcrl_bench.run.tracks import SCORES, TRACKS

    for track in TRACKS.values():
        print(f"{track.name}: {track.about}")
        print(
            f"  tasks {', '.join(track.tasks)}; budget {track.budget_text}; seeds "
            f"{', '.join(map(str, track.seeds))}"
        )
        print(f"  score: {SCORES[track.score]}")
        print(f"  run: {track.command()}")
    return 0


def _seed(text: str) -> int:
    if not re.fullmatch(r"\s*[0-9]+\s*", text):  # int() also reads "1_1" and other digits
        raise ValueError(f"--seeds {text!r}: give seeds as whole numbers, e.g. 111,222")
    return int(text)


def _add_leaderboard_verbs(verbs) -> None:
    submit = verbs.add_parser("submit", help="bundle one agent's runs into a submission file")
    submit.add_argument("results", help="a results folder written by gcrl-bench run")
    submit.add_argument("--name", required=True, help="the agent's name on the leaderboard")
    submit.add_argument(
        "--track",
        required=True,
        help="the leaderboard track: paper, lite or quick (smoke, for trying the tools, is no "
        "board's); gcrl-bench leaderboard tracks lists them",
    )
    submit.add_argument(
        "--authors",
        action="append",
        required=True,
        help="comma-separated names (required; repeatable)",
    )
    submit.add_argument("--link", required=True, help="the paper or the code (http or https)")
    submit.add_argument("--description", required=True, help="a sentence or two about the agent")
    submit.add_argument("--agent", metavar="LABEL", help="which agent label to bundle, if several")
    submit.add_argument(
        "--out", help="the file (default: this checkout's leaderboard/submissions/TRACK/NAME.json)"
    )
    submit.add_argument("--force", action="store_true", help="replace an existing --out file")
    submit.set_defaults(handler=_submit, parser=submit)

    board = verbs.add_parser("leaderboard", help="validate, verify and build the leaderboard")
    actions = board.add_subparsers(dest="action", required=True, metavar="ACTION")
    check = actions.add_parser("validate", help="check submission files; exit 1 if any is invalid")
    check.add_argument("files", nargs="+", metavar="FILE")
    check.set_defaults(handler=_leaderboard_validate, parser=check)
    replay = actions.add_parser(
        "verify", help="re-run a submission's seeds for a few epochs and compare the records"
    )
    replay.add_argument("file", metavar="FILE")
    replay.add_argument(
        "--epochs",
        type=_count,
        default=2,
        help="epochs replayed per run (default: %(default)s); the board's verified 'yes' needs "
        "every epoch of every run replayed, and --record",
    )
    replay.add_argument(
        "--jobs",
        type=_count,
        default=1,
        help="runs replayed at a time, one process each, each with the torch threads its run "
        "recorded (default: %(default)s)",
    )
    replay.add_argument(
        "--check",
        choices=("auto", "exact", "tolerance"),
        default="auto",
        help="exact: every epoch record identical, as on the CPU kernels a run was made with; "
        "tolerance: success rates within a binomial interval of the test episodes and biases "
        "within 25%% (docs/metrics.md), for other kernels; auto (default): exact where a run "
        "recorded this CPU, elsewhere exact if its records come back identical, else tolerance",
    )
    replay.add_argument(
        "--trust-code",
        action="store_true",
        help="replay a plug-in agent's submission, which imports and runs its code as you",
    )
    replay.add_argument("--seeds", help="which seeds, e.g. 111,222 (default: all)")
    replay.add_argument("--tasks", help="which tasks, comma-separated (default: all)")
    replay.add_argument(
        "--record",
        action="store_true",
        help="on a full match, write DIR/verified/TRACK/NAME.json for the board, keeping "
        "the runs an earlier record of the same setup replayed",
    )
    replay.add_argument(
        "--dir",
        default="leaderboard",
        help="the leaderboard folder --record writes into (default: %(default)s, in the current "
        "folder)",
    )
    replay.set_defaults(handler=_leaderboard_verify, parser=replay)
    build = actions.add_parser("build", help="README.md, index.html, plots from submissions/")
    build.add_argument(
        "--dir",
        default="leaderboard",
        help="the folder holding submissions/ (default: %(default)s, in the current folder)",
    )
    build.add_argument(
        "--reps",
        type=_count,
        default=2000,
        help="bootstrap resamples per interval (default: %(default)s)",
    )
    build.set_defaults(handler=_leaderboard_build, parser=build)
    tracks = actions.add_parser("tracks", help="the tracks: tasks, budget, seeds, score")
    tracks.set_defaults(handler=_leaderboard_tracks, parser=tracks)


def _budget_help() -> str:
    """What each budget means, from the budget table itself."""
    from gcrl_bench.run.budgets import BUDGETS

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


class _Parser(argparse.ArgumentParser):
    """Usage errors on one line, as every other error of the command."""

    def error(self, message: str):
        self.exit(2, f"gcrl-bench: error: {message}; see {self.prog} --help\n")


def _count(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of at least 1")
    return value


def _add_backend_options(run) -> None:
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
        type=_count,
        metavar="N",
        help="CPUs, and torch threads, of each run (default: cores / jobs, less one with "
        "--overlap, which leaves that core to the run's collector, at least 1; 1 with Ray, "
        "which gives an overlapping run one CPU more for its collector)",
    )


def _add_reference_option(parser) -> None:
    parser.add_argument(
        "--reference",
        metavar="AGENT",
        help="the report's probability of improvement compares every agent with this one (a "
        "label such as mher-n3, or an agent such as br-mher); default: br-mher where the "
        "results have it, else the first of the study's agents they have; an agent alone is "
        "compared with the board's runs of the reference on the results' track",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="gcrl-bench",
        description="Benchmark suite for multi-step off-policy goal-conditioned RL.",
    )
    parser.add_argument("--version", action="version", version=f"gcrl-bench {__version__}")
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="COMMAND")
    listing = verbs.add_parser("list", help="list the tasks, suites and agents")
    listing.set_defaults(handler=_list, parser=listing)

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
    seeds = run.add_mutually_exclusive_group()
    seeds.add_argument(
        "--seeds",
        default="5",
        help="a count of the study's seeds (3 means 111, 222, 333) or a comma list of seeds "
        "(default: %(default)s, i.e. 111 to 555)",
    )
    seeds.add_argument("--seed", type=int, help="one seed, instead of --seeds")
    run.add_argument(
        "--steps",
        type=_count,
        help="n, the window of the multi-step agents (default: 3; the study used 3, 5, 7 on "
        "robotics, 3, 5, 10 on the grid); HER and WGCSL have no n",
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
        type=_count,
        default=1,
        help="runs at a time, one process each, the cores shared between them "
        "(default: %(default)s)",
    )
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
    run.add_argument(
        "--out",
        default="results",
        help="results folder: OUT/runs/TASK/LABEL/seedS/ holds each run's records, progress.csv "
        "and tensorboard/ (LABEL: the agent, its n and what sets the run apart, e.g. mher-n3, "
        "her,overlap); OUT/report.md the report (default: %(default)s)",
    )
    _add_backend_options(run)
    run.add_argument("--no-report", action="store_true", help="skip the report at the end")
    _add_reference_option(run)
    run.set_defaults(handler=_run, parser=run)

    report = verbs.add_parser("report", help="tables and plots from a results folder")
    report.add_argument("results", help="a results folder written by gcrl-bench run")
    _add_reference_option(report)
    report.set_defaults(handler=_report, parser=report)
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
    check.set_defaults(handler=_check, parser=check)
    _add_leaderboard_verbs(verbs)
    return parser


def _check_names(args: argparse.Namespace) -> None:
    """The agent and task names `run` and `check` were given, checked before anything loads."""
    from gcrl_bench.envs import resolve_tasks
    from gcrl_bench.run.plugins import check_agent_names

    if args.handler in (_run, _check):
        check_agent_names(args.agent)
        resolve_tasks(args.task)
    if args.handler is _run and args.reference is not None:  # said now, not after the runs
        from gcrl_bench.report.plots import base_name
        from gcrl_bench.run.plugins import agent_entry_points

        run = [part.strip().replace(":", ".") for part in args.agent.split(",")]
        known = list(dict.fromkeys([*agent_entry_points(), *run]))
        if base_name(args.reference) not in known and args.reference not in run:
            raise ValueError(
                f"--reference {args.reference} is no agent of this run nor a built-in; give one "
                f"of {', '.join(known)}"
            )


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt  # a SIGTERM stops a run as Ctrl-C does, workers included


def _stdout_reader_gone() -> bool:
    """Whether stdout is a pipe whose reading end has been closed."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll, or stdout is no file
        return False


@contextlib.contextmanager
def _interrupts_held() -> Iterator[None]:
    """Ctrl-C held back until the block ends, then raised: one that lands while torch's C++ core
    loads aborts the process instead (pybind11 cannot pass KeyboardInterrupt on)."""
    pressed = []
    previous = signal.signal(signal.SIGINT, lambda *_: pressed.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pressed:
        raise KeyboardInterrupt


def _interrupted(args: argparse.Namespace) -> int:
    # a run keeps every finished epoch on disk; the other commands have nothing to resume
    then = "; rerun the same command to resume" if args.handler is _run else ""
    print(f"gcrl-bench: interrupted{then}", file=sys.stderr)
    return 130


def main(argv: list[str] | None = None) -> int:
    args, unknown = build_parser().parse_known_args(argv)
    if unknown:  # said by the command's own parser, so that its --help is the one named
        args.parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    if args.handler is not _list and (missing := bench_missing()):
        print(
            f"gcrl-bench: error: {args.parser.prog} needs the bench extra ({', '.join(missing)} "
            f"missing); {INSTALL_BENCH}",
            file=sys.stderr,
        )
        return 2
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        with _interrupts_held():  # the imports of every command
            from gcrl_bench.run.plugins import PluginError
            from gcrl_bench.run.records import RecordError
    except KeyboardInterrupt:
        return _interrupted(args)
    try:
        with _interrupts_held():
            _check_names(args)  # a typo is said before torch loads, in a second rather than 7
            if args.handler not in (_list, _leaderboard_tracks) and importlib.util.find_spec(
                "torch"
            ):
                import torch  # noqa: F401
        return args.handler(args)
    except BrokenPipeError as error:
        if not _stdout_reader_gone():  # another pipe broke: an error like any other
            print(f"gcrl-bench: error: {error}", file=sys.stderr)
            return 2
        # the reader went away (`gcrl-bench list | head`): nothing to say, and exit's flush of
        # stdout must not say it either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except (KeyError, ValueError, OSError, RecordError, PluginError) as error:
        # names, settings, records, files: one line; a traceback is for bugs; a
        # LeaderboardError (only where gcrl_bench.board.leaderboard was imported) lists its problems
        board = sys.modules.get("gcrl_bench.board.leaderboard")
        print(f"gcrl-bench: error: {error}", file=sys.stderr)
        return 1 if board is not None and isinstance(error, board.LeaderboardError) else 2
    except KeyboardInterrupt:
        return _interrupted(args)


if __name__ == "__main__":
    sys.exit(main())
