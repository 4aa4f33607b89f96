"""A problem of a submission file, as validation and forensics both report it: where in the file
(`runs[3].seed`) and what is wrong, in the file's order, one line for a message repeated on many
runs."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    path: str  # where in the file, e.g. "runs[3].seed"; "(top level)" for the whole document
    message: str

    def __post_init__(self) -> None:  # a forged field can be a megabyte, and messages quote it
        object.__setattr__(self, "path", _shorten(_printable(self.path), 200))
        object.__setattr__(self, "message", _shorten(_printable(self.message), 600))

    def __str__(self) -> str:
        return f"{self.path}: {self.message}"


def json_path(parts: Sequence[str | int]) -> str:
    """["runs", 3, "seed"] -> "runs[3].seed"; [] -> "(top level)"."""
    text = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts).lstrip(".")
    return text or "(top level)"


def in_file_order(problems: list[Problem]) -> list[Problem]:
    """ "runs[10]" after "runs[9]"; the whole document first."""
    return sorted(problems, key=lambda p: _natural(p.path))


def _natural(path: str) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path)]


def grouped(problems: Sequence[Problem]) -> list[str]:
    """Problems as lines, one line for a message repeated on many runs."""
    groups: dict[tuple[str, str], list[str]] = {}
    for problem in problems:
        shape = re.sub(r"\[\d+\]", "[*]", problem.path)
        groups.setdefault((shape, problem.message), []).append(problem.path)
    lines = []
    for (shape, message), paths in groups.items():
        if len(paths) == 1:
            lines.append(f"{paths[0]}: {message}")
        else:
            shown = ", ".join(paths[:3]) + (", ..." if len(paths) > 3 else "")
            lines.append(f"{shape} ({len(paths)} times: {shown}): {message}")
    return lines


def _printable(text: str) -> str:
    """`text` with any lone surrogate (a key that is no text, quoted) as its escape, '\\udce9',
    so that a terminal can print it."""
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def _shorten(text: str, limit: int) -> str:
    """The head and the tail of a long text: the value quoted, then what is wrong with it."""
    if len(text) <= limit:
        return text
    head = limit * 2 // 3
    return f"{text[:head]} ... {text[len(text) - (limit - head - 5) :]}"
