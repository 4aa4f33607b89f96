"""`--set key=text`: the text of a setting read as the typed value of a budget or agent field."""

from __future__ import annotations

import json
import math
import re
from typing import Any


def parse_value(key: str, text: str, kind: type | None, optional: bool = False) -> Any:
    """Reads a `--set key=text` as `kind` (bool, int, float, str; None: JSON, else the text).

    The canonical value is what counts: "0.5" and ".5" give the same float, so the same run.
    """
    if optional and text.lower() in ("none", "null"):
        return None
    if kind is str:
        return text
    if kind is bool:
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError(f"--set {key}={text!r}: {key} takes true or false")
        return text.lower() in ("true", "1")
    or_none = " or none" if optional else ""
    if kind is int:
        if not re.fullmatch(r"[+-]?[0-9]+", text):  # int() also reads "3_0" and "٣"
            raise ValueError(f"--set {key}={text!r}: {key} takes a whole number{or_none}")
        return int(text)
    if kind is float:
        try:
            if not text.isascii() or "_" in text:  # float() also reads "1_0" and "١"
                raise ValueError
            value = float(text)
        except ValueError:
            raise ValueError(f"--set {key}={text!r}: {key} takes a number{or_none}") from None
    else:
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            return text
    if isinstance(value, float) and not math.isfinite(value):  # records are strict JSON
        raise ValueError(f"--set {key}={text!r}: {key} takes a finite number")
    return value
