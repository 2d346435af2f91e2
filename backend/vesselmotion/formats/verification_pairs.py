"""The static-verification pairs file: which motions file holds which known displacement.

Layout (docs/formats-analysis.md)::

    # length_unit: mm      units of the known values: m | cm | mm (default m)
    # angle_unit: deg      deg | rad (default deg)
    # scale: 100           optional: N of the 1:N model (for the prototype values)
    motions,start_s,end_s,surge,sway,heave,roll,pitch,yaw
    static/surge_10mm.csv,,,10,,,,,
    run.csv,12.0,18.0,,,50,,,

- ``motions``: a motions file (CSV or JSON), relative to the pairs file's folder. Its
  motions must be relative to the reference (undisplaced) pose: the recording starts in
  the reference pose, or was processed with a reference frame of that pose.
- ``start_s`` / ``end_s`` (optional columns, empty = the whole file): the window in which
  the vessel is held still in the displaced pose.
- One column per DOF that was moved, any subset; an empty field = not moved in this row.
  A row needs at least one known value, and a known value cannot be 0 (a % error needs
  it: leave the field empty instead).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import FormatError
from ..motion.series import DOFS, TRANSLATION_DOFS
from ._fields import read_text_file
from .reference import ANGLE_UNITS, LENGTH_UNITS

__all__ = ["PairRow", "PairsFile", "parse_pairs", "read_pairs"]


@dataclass(frozen=True)
class PairRow:
    """One row: the motions file, its window (s, None = open) and the known values (m, deg)."""

    motions: Path
    start_s: float | None
    end_s: float | None
    known: dict
    line: int


@dataclass(frozen=True)
class PairsFile:
    rows: tuple[PairRow, ...]
    scale: float | None
    source: str


def _num(text: str, source: str, where: str, empty_ok: bool = True) -> float | None:
    text = text.strip()
    if not text and empty_ok:
        return None
    try:
        x = float(text)
    except ValueError:
        raise FormatError(source, where, f"a number{' or empty' if empty_ok else ''}, got {text!r}") from None
    if not math.isfinite(x):
        raise FormatError(source, where, f"a finite number, got {text!r}")
    return x


def _settings(meta: dict, source: str) -> tuple[float, float, float | None]:
    lu, au = meta.get("length_unit", "m"), meta.get("angle_unit", "deg")
    if lu not in LENGTH_UNITS:
        raise FormatError(source, "length_unit", f"one of {', '.join(LENGTH_UNITS)}, got {lu!r}")
    if au not in ANGLE_UNITS:
        raise FormatError(source, "angle_unit", f"one of {', '.join(ANGLE_UNITS)}, got {au!r}")
    scale = _num(meta["scale"], source, "scale", False) if "scale" in meta else None
    if scale is not None and scale <= 0:
        raise FormatError(source, "scale", f"N > 0 of the 1:N model, got {scale}")
    return LENGTH_UNITS[lu], ANGLE_UNITS[au], scale


def _row(fields: list[str], names: list[str], factors: tuple[float, float], base: Path, source: str,
         lineno: int) -> PairRow:
    cell = dict(zip(names, fields))
    where = lambda c: f"line {lineno} column {c}"  # noqa: E731
    if not cell["motions"].strip():
        raise FormatError(source, where("motions"), "the path of a motions file, got an empty field")
    known = {}
    for dof in DOFS:
        if dof in cell:
            v = _num(cell[dof], source, where(dof))
            if v == 0:
                raise FormatError(source, where(dof), "a non-zero known displacement (leave it empty when not moved)")
            if v is not None:
                known[dof] = v * (factors[0] if dof in TRANSLATION_DOFS else factors[1])
    if not known:
        raise FormatError(source, f"line {lineno}", "at least one known displacement in a DOF column")
    start = _num(cell.get("start_s", ""), source, where("start_s"))
    end = _num(cell.get("end_s", ""), source, where("end_s"))
    if start is not None and end is not None and end <= start:
        raise FormatError(source, where("end_s"), f"an end after the start ({start:g} s), got {end:g}")
    return PairRow(base / cell["motions"].strip(), start, end, known, lineno)


def parse_pairs(text: str, source: str = "<pairs>", base: Path = Path(".")) -> PairsFile:
    """Parse a pairs file (module docstring); motions paths are resolved against ``base``."""
    meta: dict[str, str] = {}
    names = None
    rows = []
    factors = (1.0, 1.0)
    scale = None
    for lineno, line in enumerate(io.StringIO(text, newline=None), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            key, sep, value = s[1:].partition(":")
            if sep and key.strip():
                meta[key.strip()] = value.strip()
            continue
        fields = next(csv.reader([s]))
        if names is None:
            names = [f.strip().lower() for f in fields]
            if "motions" not in names or not any(d in names for d in DOFS):
                raise FormatError(source, f"line {lineno} (header)", "a motions column and at least one DOF column "
                                                                     f"({', '.join(DOFS)})")
            *factors, scale = _settings(meta, source)
            continue
        if len(fields) != len(names):
            raise FormatError(source, f"line {lineno}", f"{len(names)} fields as in the header, got {len(fields)}")
        rows.append(_row(fields, names, tuple(factors), base, source, lineno))
    if not rows:
        raise FormatError(source, "", "a header and at least one row (motions file, known displacement)")
    return PairsFile(tuple(rows), scale, source)


def read_pairs(path) -> PairsFile:
    """Read a pairs file; its motions paths are relative to its folder."""
    text, source = read_text_file(Path(path))
    return parse_pairs(text, source, Path(path).parent)
