"""Numbers and Markdown for reports and the leaderboard: one format, one table writer, one
escaping rule for text that users wrote."""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Sequence
from urllib.parse import quote


def fmt(x: float | None, digits: int = 2) -> str:
    """A number as the tables show it; n/a for a missing one."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if abs(x) >= 10**6:
        return f"{x:.2g}"  # a fixed-point 1e308 would be 300 digits wide
    return f"{x:.{digits}f}"


def fmt_interval(low: float, high: float, digits: int = 2) -> str:
    return "[n/a]" if math.isnan(low) else f"[{fmt(low, digits)}, {fmt(high, digits)}]"


def fmt_estimate(value: float, low: float, high: float, digits: int = 2) -> str:
    """`0.30 [0.28, 0.32]`; the value alone without an interval."""
    interval = "" if math.isnan(low) else " " + fmt_interval(low, high, digits)
    return fmt(value, digits) + interval


def md_table(
    header: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[bool] | None = None
) -> list[str]:
    """A Markdown table; `right` marks the right-aligned (numeric) columns."""
    align = ["---"] * len(header) if right is None else ["---:" if r else ":---" for r in right]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+!|~>])")


def md_text(text: str) -> str:
    """User text as literal Markdown in a table cell: one line, every markup character escaped,
    `<` and `&` as entities (no raw HTML)."""
    text = " ".join(str(text).split()).replace("&", "&amp;").replace("<", "&lt;")
    return _MARKDOWN_SPECIAL.sub(r"\\\1", text)


_URL_SAFE = ":/?#@!$&*+,;=%~.-_'"  # kept as typed; everything else is percent-encoded


def md_link(text: str, url: str) -> str:
    """[text](url) that neither text nor url can break out of: the url's brackets, spaces and
    pipes are percent-encoded."""
    return f"[{md_text(text)}]({quote(url, safe=_URL_SAFE)})"


TIE_DECIMALS = 6  # float32 success rates leave the same IQM unequal in its 8th decimal
TIE = 10.0**-TIE_DECIMALS  # aggregates closer than this tie


def ranked(names: Sequence[str], points: dict[str, Sequence[float]]) -> list[str]:
    """Names by IQM, then mean (the first two aggregates), best first; values within TIE of
    each other tie, and the name breaks a tie of both."""

    def order(a: str, b: str) -> int:
        for x, y in zip(points[a][:2], points[b][:2], strict=True):
            if abs(x - y) > TIE:
                return -1 if x > y else 1
        return -1 if a < b else int(a > b)

    return sorted(names, key=functools.cmp_to_key(order))
