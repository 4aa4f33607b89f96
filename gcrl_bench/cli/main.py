"""The `gcrl-bench` command line: the verbs' parsers put together, and main(), which runs one verb
and turns what stops it (a bad input, Ctrl-C, a closed pipe) into a line and an exit status."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import select
import signal
import sys
from collections.abc import Iterator

from gcrl_bench import __version__
from gcrl_bench.cli.board import add_board_verbs
from gcrl_bench.cli.check import add_check_verb
from gcrl_bench.cli.common import INSTALL_BENCH, Parser, Verb, bench_missing
from gcrl_bench.cli.listing import add_list_verb
from gcrl_bench.cli.report import add_report_verb
from gcrl_bench.cli.run import add_run_verb
from gcrl_bench.run.plugins import PluginError
from gcrl_bench.run.records import RecordError

# names, settings, records, files: said in one line, exit 2; a traceback is for bugs
INPUT_ERRORS = (KeyError, ValueError, OSError, RecordError, PluginError)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="gcrl-bench",
        description="Benchmark suite for multi-step off-policy goal-conditioned RL.",
    )
    parser.add_argument("--version", action="version", version=f"gcrl-bench {__version__}")
    verbs = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_list_verb(verbs)
    add_run_verb(verbs)
    add_report_verb(verbs)
    add_check_verb(verbs)
    add_board_verbs(verbs)
    return parser


def main(argv: list[str] | None = None) -> int:
    args, unknown = build_parser().parse_known_args(argv)
    if unknown:  # said by the command's own parser, so that its --help is the one named
        args.parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    verb: Verb = args.verb
    if verb.needs_bench and (missing := bench_missing()):
        print(
            f"gcrl-bench: error: {args.parser.prog} needs the bench extra ({', '.join(missing)} "
            f"missing); {INSTALL_BENCH}",
            file=sys.stderr,
        )
        return 2
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        with _interrupts_held():
            if verb.check_names is not None:
                verb.check_names(args)  # a typo is said before torch loads
            if verb.loads_torch and importlib.util.find_spec("torch"):
                import torch  # noqa: F401  (seconds on a cold cache; Ctrl-C waits for it)
        return verb.handler(args)
    except BrokenPipeError as error:
        return _pipe_broken(error)
    except INPUT_ERRORS as error:
        print(f"gcrl-bench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # a run keeps every finished epoch on disk; the other commands have nothing to resume
        then = "; rerun the same command to resume" if verb.resumable else ""
        print(f"gcrl-bench: interrupted{then}", file=sys.stderr)
        return 130


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt  # a SIGTERM stops a run as Ctrl-C does, workers included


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


def _pipe_broken(error: BrokenPipeError) -> int:
    if not _stdout_reader_gone():  # another pipe broke: an error like any other
        print(f"gcrl-bench: error: {error}", file=sys.stderr)
        return 2
    # the reader went away (`gcrl-bench list | head`): nothing to say, and exit's flush of
    # stdout must not say it either
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 128 + signal.SIGPIPE


def _stdout_reader_gone() -> bool:
    """Whether stdout is a pipe whose reading end has been closed."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll, or stdout is no file
        return False


if __name__ == "__main__":
    sys.exit(main())
