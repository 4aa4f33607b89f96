"""What the verbs share: how a verb declares itself to main(), and the option types and option
groups several verbs read the same way (counts, comma lists, seeds)."""

from __future__ import annotations

import argparse
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gcrl_bench.board.validation import grouped
from gcrl_bench.run.specs import check_seed, parse_seeds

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


@dataclass(frozen=True)
class Verb:
    """What main() needs to know of a verb besides its handler."""

    handler: Callable[[argparse.Namespace], int]
    # said before torch loads, in a second rather than 7: a typo in the names it was given
    check_names: Callable[[argparse.Namespace], None] | None = None
    needs_bench: bool = True  # `list` shows the tasks on an environments-only install
    loads_torch: bool = True  # loaded while Ctrl-C is held back (see main._interrupts_held)
    resumable: bool = False  # an interrupted `run` keeps its epochs: rerunning resumes it


def declare(parser: argparse.ArgumentParser, verb: Verb) -> None:
    parser.set_defaults(verb=verb, parser=parser)


class Parser(argparse.ArgumentParser):
    """Usage errors on one line, as every other error of the command."""

    def error(self, message: str):
        self.exit(2, f"gcrl-bench: error: {message}; see {self.prog} --help\n")


def whole_number(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of at least 1")
    return value


def items(text: str) -> list[str]:
    """The items of a comma list, as `run` reads its lists: `111,` and `111, 222` are lists."""
    return [item.strip() for item in text.split(",") if item.strip()]


def names(option: str, found: list[str], valid: str) -> list[str]:
    if not found:
        raise ValueError(f"{option} names nothing; give {valid}")
    return found


SEEDS_SYNTAX = "a count of the study's seeds (3 means 111, 222, 333) or a comma list (111,222)"


def add_seed_options(parser: argparse.ArgumentParser, default: str | None, every: str) -> None:
    """--seeds and --seed, one syntax for every verb; `every` says what no option means."""
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument(
        "--seeds",
        default=default,
        help=f"{SEEDS_SYNTAX}; one seed is --seed 111 or --seeds 111, (default: {every})",
    )
    seeds.add_argument("--seed", type=int, help="one seed, instead of --seeds")


def chosen_seeds(args: argparse.Namespace) -> list[int] | None:
    """The seeds --seed or --seeds name; None where neither was given and --seeds has no
    default (every seed)."""
    if args.seed is not None:
        return [check_seed(args.seed)]
    return None if args.seeds is None else parse_seeds(args.seeds)


def print_problems(where: str, problems: list) -> None:
    """A submission's problems, grouped, under a line that says where they are."""
    print(f"{where}: {len(problems)} problem(s)")
    for line in grouped(problems):
        print(f"  {line}")


def nearest_folder(out: Path) -> Path:
    """The closest existing folder above `out`, where its missing folders would be made."""
    place = next(p for p in out.absolute().parents if p.exists())
    if not place.is_dir():
        raise ValueError(f"--out {out}: {place} is a file, so no folder can be made there")
    return place
