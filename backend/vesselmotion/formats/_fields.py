"""Field checks shared by the JSON readers.

Every failure is a :class:`~vesselmotion.errors.FormatError` naming the file (``source``),
the dotted path of the field (``targets[1].size``) and what was expected there, so that a
user can fix the file from the message alone.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import FormatError

__all__ = [
    "describe",
    "join",
    "read_text_file",
    "parse_json",
    "load_json_file",
    "write_json_file",
    "expect_mapping",
    "require",
    "expect_string",
    "expect_number",
    "expect_int",
    "expect_vector",
    "expect_matrix",
]

_MISSING = object()


def describe(value, limit: int = 60) -> str:
    """A short, readable rendering of an offending value for error messages."""
    if value is None:
        return "null"
    if isinstance(value, (list, tuple)):
        text = f"{len(value)} items {json.dumps(value, default=str)}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def join(prefix: str, key) -> str:
    """Dotted field path: ``join("targets[1]", "size") -> "targets[1].size"``."""
    if isinstance(key, int):
        return f"{prefix}[{key}]"
    return f"{prefix}.{key}" if prefix else str(key)


def read_text_file(path) -> tuple[str, str]:
    """(text, source) of a UTF-8 file; FormatError when it is missing or not text."""
    source = str(path)
    p = Path(path)
    if not p.exists():
        raise FormatError(source, "", "file not found; check the path")
    if not p.is_file():
        raise FormatError(source, "", "is not a regular file; expected a file")
    try:
        return p.read_text(encoding="utf-8"), source
    except UnicodeDecodeError as exc:
        raise FormatError(source, "", f"UTF-8 text, got undecodable bytes at offset {exc.start}") from None


def parse_json(text: str, source: str):
    """Parse JSON text; a syntax error names its line and column."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(source, f"line {exc.lineno} column {exc.colno}", f"valid JSON ({exc.msg})") from None


def load_json_file(path) -> tuple[object, str]:
    """(parsed JSON, source) of a file."""
    text, source = read_text_file(path)
    return parse_json(text, source), source


def write_json_file(path, obj) -> None:
    """Write ``obj`` as indented JSON, atomically (a reader never sees half a file).

    NaN and infinities are refused (``ValueError``): they are not JSON.
    """
    p = Path(path)
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"
    fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def expect_mapping(value, source: str, field: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise FormatError(source, field, f"expected an object {{...}}, got {describe(value)}")
    return value


def require(d: Mapping, key: str, source: str, prefix: str = "", default=_MISSING):
    """``d[key]``; a missing key is a FormatError unless a default is given."""
    if key in d and d[key] is not None:
        return d[key]
    if default is not _MISSING:
        return default
    raise FormatError(source, join(prefix, key), "required field is missing")


def expect_string(value, source: str, field: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise FormatError(source, field, f"expected a non-empty string, got {describe(value)}")
    return value


def parse_number(text: str, source: str, where: str, empty_ok: bool = False) -> float:
    """A finite number from a text field (CSV cell); empty gives NaN when ``empty_ok``.

    Raises FormatError naming ``where`` (e.g. "line 4 column heave") otherwise.
    """
    text = text.strip()
    if not text:
        if empty_ok:
            return math.nan
        raise FormatError(source, where, "a number, got an empty field")
    try:
        x = float(text)
    except ValueError:
        raise FormatError(source, where, f"a number{' or empty' if empty_ok else ''}, got {text!r}") from None
    if not math.isfinite(x):
        raise FormatError(source, where, f"a finite number{' (leave it empty when missing)' if empty_ok else ''}, "
                                         f"got {text!r}")
    return x


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def expect_number(value, source: str, field: str, *, positive: bool = False,
                  nonnegative: bool = False) -> float:
    """A finite real number (optionally > 0 or >= 0)."""
    if not _is_number(value):
        raise FormatError(source, field, f"expected a number, got {describe(value)}")
    x = float(value)
    if not np.isfinite(x):
        raise FormatError(source, field, f"expected a finite number, got {x}")
    if positive and not x > 0:
        raise FormatError(source, field, f"expected a number > 0, got {x:g}")
    if nonnegative and not x >= 0:
        raise FormatError(source, field, f"expected a number >= 0, got {x:g}")
    return x


def expect_int(value, source: str, field: str, minimum: int | None = None) -> int:
    """An integer (a float with an integral value such as 3.0 is accepted)."""
    if not _is_number(value) or not np.isfinite(float(value)) or float(value) != int(value):
        raise FormatError(source, field, f"expected an integer, got {describe(value)}")
    i = int(value)
    if minimum is not None and i < minimum:
        raise FormatError(source, field, f"expected an integer >= {minimum}, got {i}")
    return i


def _flat_numbers(value, source: str, field: str) -> np.ndarray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise FormatError(source, field, f"expected a list of numbers, got {describe(value)}")
    out = []
    for i, v in enumerate(value):
        out.append(expect_number(v, source, join(field, i)))
    return np.array(out, dtype=float)


def expect_vector(value, source: str, field: str, lengths, what: str | None = None) -> np.ndarray:
    """A flat list of finite numbers whose length is in ``lengths`` (an int or a tuple).

    A column or row vector (``[[a], [b], ...]`` or ``[[a, b, ...]]``) is flattened first,
    since OpenCV tools write distortion coefficients both ways.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (list, tuple)) for v in value):
        rows = [len(v) for v in value]
        if len(value) == 1 or all(r == 1 for r in rows):
            value = [x for v in value for x in v]
    arr = _flat_numbers(value, source, field)
    allowed = (lengths,) if isinstance(lengths, int) else tuple(lengths)
    if arr.size not in allowed:
        if what is None:
            names = [str(n) for n in allowed]
            what = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
        raise FormatError(source, field, f"expected {what} numbers, got {arr.size}")
    return arr


def expect_matrix(value, source: str, field: str, shape: tuple[int, int]) -> np.ndarray:
    """A nested list of finite numbers with the given (rows, cols)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    rows, cols = shape
    if not isinstance(value, (list, tuple)) or len(value) != rows:
        raise FormatError(source, field, f"expected {rows} rows of {cols} numbers, got {describe(value)}")
    out = []
    for i, row in enumerate(value):
        r = _flat_numbers(row, source, join(field, i))
        if r.size != cols:
            raise FormatError(source, join(field, i), f"expected {cols} numbers, got {r.size}")
        out.append(r)
    return np.array(out)
