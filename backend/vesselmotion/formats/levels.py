"""Water levels (tide) CSV -> ``(t_s, level_m)`` for the under-keel clearance.

Layout (docs/formats-analysis.md)::

    # datum: chart datum
    t,level
    0,1.52
    600,1.61

- Time column ``t`` (seconds, on the same clock as the motions it is used with: from the
  start of a recording, or UNIX seconds for a live stream) **or** ``time`` (ISO 8601 with a
  UTC offset, e.g. ``2024-05-01T10:00:00Z``; converted to UNIX seconds).
- Level column ``level`` (also ``level_m`` or ``tide``): metres above chart datum.
- Times must increase; empty or non-numeric fields are errors naming the line and column.
"""

from __future__ import annotations

import csv
import io
from datetime import datetime
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ._fields import parse_number, read_text_file

__all__ = ["parse_levels", "read_levels"]

_LEVEL_NAMES = ("level", "level_m", "tide")


def _time_value(text: str, iso: bool, source: str, where: str) -> float:
    text = text.strip()
    if iso:
        try:
            stamp = datetime.fromisoformat(text.replace("Z", "+00:00"))
        except ValueError:
            raise FormatError(source, where, f"an ISO 8601 time such as 2024-05-01T10:00:00Z, got {text!r}") from None
        if stamp.tzinfo is None:
            raise FormatError(source, where, f"a time with its UTC offset (…Z or …+02:00), got {text!r}")
        return stamp.timestamp()
    return parse_number(text, source, where)


def _columns(names: list[str], source: str, lineno: int) -> tuple[int, bool, int]:
    where = f"line {lineno} (header)"
    if "t" in names:
        t_col, iso = names.index("t"), False
    elif "time" in names:
        t_col, iso = names.index("time"), True
    else:
        raise FormatError(source, where, "a time column t (seconds) or time (ISO 8601)")
    levels = [names.index(n) for n in _LEVEL_NAMES if n in names]
    if len(levels) != 1:
        raise FormatError(source, where, f"one level column named one of {', '.join(_LEVEL_NAMES)} (m above chart datum)")
    return t_col, iso, levels[0]


def parse_levels(text: str, source: str = "<levels>") -> tuple[np.ndarray, np.ndarray]:
    """``(t_s, level_m)`` from levels CSV text (module docstring)."""
    header = None
    t, lv = [], []
    for lineno, line in enumerate(io.StringIO(text, newline=None), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = next(csv.reader([s]))
        if header is None:
            names = [f.strip().lower() for f in fields]
            header = (len(names), *_columns(names, source, lineno))
            continue
        n, t_col, iso, l_col = header
        if len(fields) != n:
            raise FormatError(source, f"line {lineno}", f"{n} fields as in the header, got {len(fields)}")
        t.append(_time_value(fields[t_col], iso, source, f"line {lineno} column {'time' if iso else 't'}"))
        lv.append(parse_number(fields[l_col], source, f"line {lineno} column level"))
        if len(t) > 1 and t[-1] <= t[-2]:
            raise FormatError(source, f"line {lineno}", "a time after the previous row's: sort the levels by time")
    if header is None or not t:
        raise FormatError(source, "", "a header (t,level) and at least one row of levels")
    return np.array(t), np.array(lv)


def read_levels(path_or_file) -> tuple[np.ndarray, np.ndarray]:
    """Read a levels CSV from a path or a text file object (see :func:`parse_levels`)."""
    if hasattr(path_or_file, "read"):
        return parse_levels(path_or_file.read(), str(getattr(path_or_file, "name", "<levels>")))
    text, source = read_text_file(Path(path_or_file))
    return parse_levels(text, source)
