"""Range checks of agent settings, run when a config is built, so bad values fail before a run.

A config's `__post_init__` calls `check_range` (or `check_flag`) for each field it declares; the
error is one line naming the field, the value and the valid range.
"""

from __future__ import annotations

import math
import numbers

FLOAT32_MAX = 3.4028234663852886e38  # torch computes in float32: a setting beyond overflows there


def check_range(
    config: object,
    name: str,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    above: bool = False,
    integer: bool = False,
    none: str | None = None,
) -> None:
    """Raises ValueError unless low <= config.name <= high (low < value with `above`).

    `integer` asks for a whole number; `none`, when given, says what None means and allows it.
    NaN and non-numbers (bools included) are never in range, nor a fraction beyond float32's.
    """
    value = getattr(config, name)
    if value is None and none is not None:
        return
    is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if integer:
        is_number = is_number and isinstance(value, numbers.Integral)
    # written so that NaN, which compares false with everything, fails
    in_range = is_number and (low < value if above else low <= value) and value <= high
    if in_range and (integer or abs(value) <= FLOAT32_MAX):
        return
    if high == math.inf:
        valid = f"{name} {'>' if above else '>='} {low:g}"
    else:
        lower = "" if low == -math.inf else f"{low:g} {'<' if above else '<='} "
        valid = f"{lower}{name} <= {high:g}"
    valid += ", a whole number" if integer else ""
    if none is not None:
        valid += f", or None ({none})"
    if in_range:
        valid += f", at most {FLOAT32_MAX:.4g} in size (float32's range, in which torch computes)"
    raise ValueError(f"{name} = {value!r} is out of range; valid: {valid}")


def check_flag(config: object, name: str) -> None:
    """Raises ValueError unless config.name is True or False: a config read from a file can hold
    the string "False", which Python takes as true."""
    value = getattr(config, name)
    if not isinstance(value, bool):
        raise ValueError(f"{name} = {value!r} is not a flag; valid: true or false")
