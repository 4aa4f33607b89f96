"""`gcrl-bench leaderboard verify`: replay a submission's runs and compare their records."""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path
from typing import Any

from gcrl_bench.board.submission import SubmissionError, load_submission
from gcrl_bench.board.validation import validate
from gcrl_bench.cli.common import (
    Verb,
    add_seed_options,
    chosen_seeds,
    declare,
    items,
    print_problems,
    whole_number,
)
from gcrl_bench.run.plugins import agent_class, agent_source, is_builtin_name
from gcrl_bench.run.records import RecordError, loaded_code, read_json, versions, write_json


def add_verify_action(actions) -> None:
    replay = actions.add_parser(
        "verify", help="re-run a submission's seeds for a few epochs and compare the records"
    )
    replay.add_argument("file", metavar="FILE")
    replay.add_argument(
        "--epochs",
        type=whole_number,
        default=2,
        help="epochs replayed per run (default: %(default)s); the board's verified 'yes' needs "
        "every epoch of every run replayed, and --record",
    )
    replay.add_argument(
        "--jobs",
        type=whole_number,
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
    add_seed_options(replay, None, "every seed of the submission")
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
    declare(replay, Verb(verify_submission))


def verify_submission(args: argparse.Namespace) -> int:
    # the replays train: the trainer imports torch
    from gcrl_bench.board.verify import select_runs, verify

    try:
        document, sha256 = load_submission(Path(args.file))
    except SubmissionError as error:
        raise ValueError(str(error)) from None
    if not _replayable(args, document):
        return 1
    seeds = chosen_seeds(args)
    tasks = None if args.tasks is None else items(args.tasks)
    if tasks is not None and not tasks:
        raise ValueError(f"--tasks {args.tasks!r} names no task; give tasks such as FetchReach")
    if args.record and not (Path(args.dir) / "submissions").is_dir():  # before the replays
        raise ValueError(
            f"--dir {args.dir} is not a leaderboard folder (it has no submissions/ folder); give "
            "the leaderboard folder that --record writes verified/ into"
        )
    chosen = select_runs(document, seeds, tasks)
    epochs = min(args.epochs, max(len(run["epoch_records"]) for run in chosen))
    _print_setup(args, document, chosen, epochs)

    def show_epoch(task: str, seed: int, epoch: int) -> None:
        print(f"{task} seed {seed}: epoch {epoch} of {epochs} replayed", flush=True)

    mode = _check_mode(args.check)
    replays = verify(document, args.epochs, seeds, tasks, _show, args.jobs, show_epoch, mode)
    matched = sum(r.matches for r in replays)
    checks = sorted({r.check for r in replays})
    print(f"{matched} of {len(replays)} runs match ({', '.join(checks)} check)")
    if matched < len(replays):
        print(
            "a mismatch means other code, config or seed than the submission says, or other "
            "library versions or another CPU than its runs recorded (see its runs' versions "
            "and cpu)"
        )
        return 1
    if args.record:
        return _record(args, document, sha256, replays)
    return 0


def _replayable(args: argparse.Namespace, document: dict) -> bool:
    """A valid submission of one config, whose code may run here; says why not where not.
    Settings problems are checked after --trust-code: checking them imports the agent."""
    from gcrl_bench.board.verify import settings_problems  # imports the trainer (torch)

    problems = validate(document)
    if problems:
        print_problems(f"{args.file} is not a valid submission; not replayed", problems)
        return False
    if not is_builtin_name(document["agent"]) and not args.trust_code:  # before any import
        print(
            f"{args.file}: its agent {document['agent']!r} is a plug-in, and replaying it "
            "imports that code and runs it as you; read it first, then rerun with --trust-code"
        )
        return False
    if problems := settings_problems(document):
        print(f"{args.file}: its runs are no one config of {document['agent']}; not replayed:")
        print("\n".join(f"  {problem}" for problem in problems))
        print("a submission is one config of its agent: submit each under a name of its own")
        return False
    return True


def _check_mode(check: str):
    """Which check each run gets: the one asked, or with auto, the one its CPU allows."""
    from gcrl_bench.baselines.threads import cpu  # imports torch
    from gcrl_bench.board.verify import mode_for  # imports the trainer (torch)

    if check != "auto":
        return lambda run: check
    here = cpu()
    return lambda run: mode_for(run, here)


def _print_setup(args: argparse.Namespace, document: dict, chosen: list, epochs: int) -> None:
    """What is replayed, and how this machine differs from the one the runs were made on."""
    from gcrl_bench.baselines.threads import cpu  # imports torch
    from gcrl_bench.board.verify import (  # imports the trainer (torch)
        agent_code_notes,
        code_notes,
        cpu_notes,
        resume_notes,
        version_notes,
    )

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


def _show(replay) -> None:
    """One replayed run's outcome, as it ends."""
    from gcrl_bench.board.verify import CHECKS  # imports the trainer (torch)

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


def _record(args: argparse.Namespace, document: dict, sha256: str, replays: list) -> int:
    """Writes the verification record of a full match, for the board."""
    from gcrl_bench.board.verify import verification_record, with_earlier_runs  # the trainer

    if _changed_since(args.file, sha256):  # it would vouch for what was not replayed
        print(f"{args.file} changed while it was replayed; not recorded: verify it again")
        return 1
    path = Path(args.dir) / "verified" / document["track"] / f"{document['name']}.json"
    record = verification_record(sha256, document, replays)
    record, kept = with_earlier_runs(record, _earlier_record(path), document)
    write_json(path, record)
    also = f", with {kept} run(s) its earlier record replayed on this setup" if kept else ""
    print(f"recorded: {path}{also}")
    return 0


def _earlier_record(path: Path) -> Any:
    """The verification record at `path`, None if there is none or it is unreadable (replaced)."""
    try:
        return read_json(path)
    except RecordError:
        return None


def _changed_since(file: str, sha256: str) -> bool:
    from gcrl_bench.board.verify import digest  # imports the trainer (torch)

    try:
        return digest(Path(file)) != sha256
    except OSError:  # deleted or moved: not what was read
        return True
