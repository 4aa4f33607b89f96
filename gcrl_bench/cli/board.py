"""`gcrl-bench submit` and `gcrl-bench leaderboard validate|verify|build|tracks`: from a results
folder to a submission, and from submissions to the board."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcrl_bench.board.submission import (
    SubmissionError,
    bundle,
    checkout_board,
    read_submission,
    summary,
)
from gcrl_bench.board.validation import validate
from gcrl_bench.cli.common import (
    Verb,
    declare,
    items,
    nearest_folder,
    print_problems,
    whole_number,
)
from gcrl_bench.cli.verify import add_verify_action
from gcrl_bench.run.records import write_json
from gcrl_bench.run.tracks import LISTED, SCORES, TRACKS, get_track


def add_board_verbs(verbs) -> None:
    _add_submit_verb(verbs)
    board = verbs.add_parser("leaderboard", help="validate, verify and build the leaderboard")
    actions = board.add_subparsers(dest="action", required=True, metavar="ACTION")
    check = actions.add_parser("validate", help="check submission files; exit 1 if any is invalid")
    check.add_argument("files", nargs="+", metavar="FILE")
    declare(check, Verb(validate_files))
    add_verify_action(actions)
    build = actions.add_parser("build", help="README.md, index.html, plots from submissions/")
    build.add_argument(
        "--dir",
        default="leaderboard",
        help="the folder holding submissions/ (default: %(default)s, in the current folder)",
    )
    build.add_argument(
        "--reps",
        type=whole_number,
        default=2000,
        help="bootstrap resamples per interval (default: %(default)s)",
    )
    declare(build, Verb(build_board))
    tracks = actions.add_parser("tracks", help="the tracks: tasks, budget, seeds, score")
    declare(tracks, Verb(list_tracks, loads_torch=False))


def _add_submit_verb(verbs) -> None:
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
    declare(submit, Verb(submit_runs))


def submit_runs(args: argparse.Namespace) -> int:
    track = get_track(args.track)
    authors = [name for value in args.authors for name in items(value)]
    if not authors:
        given = ", ".join(map(repr, args.authors))
        raise ValueError(f"--authors {given} names nobody; give comma-separated names")
    if not (args.description or "").strip():
        raise ValueError("--description is blank; give a sentence or two about the agent")
    if not args.link.strip():
        raise ValueError(
            "--link is blank; give the paper or the code, e.g. https://arxiv.org/abs/..."
        )
    out = _submission_file(args, track.name)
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
        print_problems(
            f"not written: the runs of {document['label']} are not a valid "
            f"submission to track {track.name}",
            problems,
        )
        return 1
    write_json(out, document)
    print(
        f"submission: {out} ({len(document['runs'])} runs of {document['label']}), valid; "
        + (
            "rebuild the board (gcrl-bench leaderboard build) and open a pull request with both"
            if track.name in LISTED
            else f"track {track.name} is for trying the tools: the public board takes "
            f"{', '.join(LISTED[:-1])} and {LISTED[-1]}"
        )
    )
    return 0


def _submission_file(args: argparse.Namespace, track: str) -> Path:
    """The file `submit` writes: --out, or the checkout's board's place for it; checked."""
    if args.out is None:
        board = checkout_board()
        if board is None:
            raise ValueError(
                "--out is needed: this gcrl-bench is not a repository checkout, so it has no "
                "leaderboard/submissions/ folder to write into"
            )
        out = board / "submissions" / track / f"{args.name}.json"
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
    nearest_folder(out)
    return out


def validate_files(args: argparse.Namespace) -> int:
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
            print_problems(file, problems)
            invalid += 1
        else:
            print(f"{file}: valid, {summary(document)}")
    return 1 if invalid else 0


def build_board(args: argparse.Namespace) -> int:
    # the board's plots and intervals import matplotlib, scipy and rliable
    from gcrl_bench.board.leaderboard import LeaderboardError, build

    if not args.dir.strip():
        raise ValueError("--dir is empty; give the leaderboard folder (leaderboard/)")
    try:
        written = build(Path(args.dir), reps=args.reps)
    except LeaderboardError as error:  # submissions the board cannot take: exit 1, as validate
        print(f"gcrl-bench: error: {error}", file=sys.stderr)
        return 1
    for path in written:
        print(f"wrote {path}")
    return 0


def list_tracks(args: argparse.Namespace) -> int:
    for track in TRACKS.values():
        print(f"{track.name}: {track.about}")
        print(
            f"  tasks {', '.join(track.tasks)}; budget {track.budget_text}; seeds "
            f"{', '.join(map(str, track.seeds))}"
        )
        print(f"  score: {SCORES[track.score]}")
        print(f"  run: {track.command()}")
    return 0
