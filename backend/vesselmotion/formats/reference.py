"""The reference-system CSV (a laboratory's optical tracker, a GNSS/IMU log...) -> :class:`ReferenceSeries`.

Layout (docs/formats-analysis.md)::

    # length_unit: mm            m | cm | mm            (default m)
    # angle_unit: deg            deg | rad              (default deg)
    # time_unit: s               s | ms                 (default s)
    # scale: model               model | prototype      (default: as the motions compared with)
    # model_scale: 100           N of the 1:N model, needed to convert between scales
    # signs: sway=-1, yaw=-1     factors taking the reference's axes to ours (default +1)
    time,surge,sway,heave,roll,pitch,yaw
    0.00,0.0,0.0,0.0,0.0,0.0,0.0

- The time column is ``t``, ``time`` or ``t_s``; then **any subset** of the six DOFs,
  named as in the motions file. A column name may carry its own unit (``heave_mm``,
  ``roll_rad``, ``surge_m``), which takes precedence over the ``*_unit`` lines. Other
  columns are ignored (listed in ``meta["ignored_columns"]``).
- Fields are separated by commas (or by ``;`` or tabs when the header has no comma). An
  empty field is a sample the reference did not measure (NaN). Times must increase.
- The same settings can be given as :class:`ReferenceOptions` (the CLI's and API's
  options); an option that contradicts the file's header is an error, not a silent override.
- Output values are in our units and axes (m, deg, s; vessel axes x forward, y port, z up,
  ZYX angles: ../shared/formats.md), at the scale the file declares.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..motion.series import DOFS, TRANSLATION_DOFS
from ._fields import parse_number, read_text_file

__all__ = ["LENGTH_UNITS", "ANGLE_UNITS", "TIME_UNITS", "ReferenceOptions", "ReferenceSeries",
           "read_reference", "parse_reference", "parse_signs"]

LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
ANGLE_UNITS = {"deg": 1.0, "rad": 180.0 / math.pi}
TIME_UNITS = {"s": 1.0, "ms": 0.001}
_TIME_NAMES = ("t", "time", "t_s")
_SCALES = ("model", "prototype")
_SETTINGS = ("length_unit", "angle_unit", "time_unit", "scale", "model_scale", "signs")


@dataclass(frozen=True)
class ReferenceOptions:
    """Declared units, scale and signs of a reference file (None: the header's or the default).

    ``signs`` maps a DOF to +1 or -1 (what its values are multiplied by).
    """

    length_unit: str | None = None
    angle_unit: str | None = None
    time_unit: str | None = None
    scale: str | None = None
    model_scale: float | None = None
    signs: Mapping[str, float] | None = None


@dataclass(frozen=True)
class ReferenceSeries:
    """A reference record in our units and axes.

    Attributes
    ----------
    t_s : ndarray (N,)
        Times on the reference's own clock, s.
    motions : ndarray (N, 6)
        surge, sway, heave [m], roll, pitch, yaw [deg]; NaN for a DOF the file lacks or a
        sample it did not measure.
    dofs : tuple of str
        The DOFs the file has, in :data:`DOFS` order.
    scale : {"model", "prototype"} or None
        As declared (None: undeclared, taken to be that of the motions it is compared with).
    model_scale : float or None
        N of the 1:N model, when declared.
    source : str
    meta : dict
    """

    t_s: np.ndarray
    motions: np.ndarray
    dofs: tuple[str, ...]
    scale: str | None = None
    model_scale: float | None = None
    source: str = "<reference>"
    meta: dict = field(default_factory=dict, compare=False)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def parse_signs(text: str, source: str = "<options>", where: str = "signs") -> dict[str, float]:
    """``"sway=-1, yaw=-1"`` -> ``{"sway": -1.0, "yaw": -1.0}``; FormatError on anything else."""
    out: dict[str, float] = {}
    for item in (p.strip() for p in text.split(",")):
        if not item:
            continue
        name, sep, value = (s.strip() for s in item.partition("="))
        if not sep or name not in DOFS or value not in ("1", "+1", "-1"):
            raise FormatError(source, where, f"DOF=+1 or DOF=-1 items separated by commas (DOFs: "
                                             f"{', '.join(DOFS)}), got {item!r}")
        out[name] = float(value)
    return out


def _header_settings(meta: dict[str, str], source: str, lines: dict[str, int]) -> dict:
    out: dict = {}
    for key in _SETTINGS:
        if key not in meta:
            continue
        value, where = meta[key].strip(), f"line {lines[key]} ({key})"
        out[key] = _setting(key, value, source, where)
    return out


def _setting(key: str, value, source: str, where: str):
    choices = {"length_unit": LENGTH_UNITS, "angle_unit": ANGLE_UNITS, "time_unit": TIME_UNITS,
               "scale": dict.fromkeys(_SCALES)}
    if key in choices:
        if value not in choices[key]:
            raise FormatError(source, where, f"one of {', '.join(choices[key])}, got {value!r}")
        return value
    if key == "model_scale":
        try:
            n = float(value)
        except (TypeError, ValueError):
            n = math.nan
        if not (math.isfinite(n) and n > 0):
            raise FormatError(source, where, f"N of the 1:N model, a number > 0, got {value!r}")
        return n
    if isinstance(value, str):
        return parse_signs(value, source, where)
    return parse_signs(",".join(f"{k}={_sign_text(v)}" for k, v in dict(value).items()), source, where)


def _sign_text(v) -> str:
    return {1.0: "+1", -1.0: "-1"}.get(v, repr(v)) if isinstance(v, (int, float)) else repr(v)


def _merged(header: dict, options: ReferenceOptions | None, source: str) -> dict:
    """Header settings completed by the options; a contradiction is a FormatError."""
    out = dict(header)
    for key in _SETTINGS:
        given = getattr(options, key, None) if options is not None else None
        if given is None:
            continue
        value = _setting(key, given, source, f"option {key}")
        if key in header and header[key] != value:
            raise FormatError(source, f"option {key}", f"the file's header says {header[key]!r} but the option "
                                                       f"says {value!r}: drop the option or fix the header")
        out[key] = value
    return out


@dataclass(frozen=True)
class _Plan:
    """Where the columns are: the header's names, the time column, {dof: (index, factor)}, the ignored names."""

    names: list[str]
    t_col: int
    dofs: dict
    ignored: list[str]


def _column_plan(names: list[str], settings: dict, source: str, lineno: int) -> _Plan:
    """Which column holds the time and each DOF (with its factor to m or deg)."""
    where = f"line {lineno} (header)"
    times = [i for i, n in enumerate(names) if n in _TIME_NAMES]
    if len(times) != 1:
        raise FormatError(source, where, f"exactly one time column named one of {', '.join(_TIME_NAMES)}; "
                                         f"found {len(times)}")
    plan: dict[str, tuple[int, float]] = {}
    ignored = []
    for i, name in enumerate(names):
        if i == times[0]:
            continue
        dof, _, unit = name.partition("_")
        if dof not in DOFS:
            ignored.append(name)
            continue
        units = LENGTH_UNITS if dof in TRANSLATION_DOFS else ANGLE_UNITS
        unit = unit or settings.get("length_unit" if dof in TRANSLATION_DOFS else "angle_unit",
                                    "m" if dof in TRANSLATION_DOFS else "deg")
        if unit not in units:
            raise FormatError(source, f"{where} column {name}", f"a {dof} unit among {', '.join(units)}, got {unit!r}")
        if dof in plan:
            raise FormatError(source, f"{where} column {name}", f"{dof} once; it is given twice")
        plan[dof] = (i, units[unit] * settings.get("signs", {}).get(dof, 1.0))
    if not plan:
        raise FormatError(source, where, f"at least one DOF column among {', '.join(DOFS)} besides the time")
    return _Plan(names, times[0], plan, ignored)


def _delimiter(line: str) -> str:
    if "," in line:
        return ","
    return ";" if ";" in line else ("\t" if "\t" in line else ",")


def parse_reference(text: str, source: str = "<reference>", options: ReferenceOptions | None = None) -> ReferenceSeries:
    """Parse reference CSV text (module docstring).

    Raises
    ------
    FormatError
        Naming the file, the line and the column at fault.
    """
    meta: dict[str, str] = {}
    meta_lines: dict[str, int] = {}
    header = None
    rows: list[tuple[int, list[str]]] = []
    for lineno, line in enumerate(io.StringIO(text, newline=None), start=1):
        s = line.rstrip("\n")
        if not s.strip():
            continue
        if s.lstrip().startswith("#"):
            key, sep, value = s.lstrip()[1:].partition(":")
            if sep and key.strip():
                meta[key.strip()] = value.strip()
                meta_lines[key.strip()] = lineno
            continue
        if header is None:
            delim = _delimiter(s)
            header = (lineno, [n.strip().lower() for n in next(csv.reader([s], delimiter=delim))])
            continue
        rows.append((lineno, next(csv.reader([s], delimiter=delim))))
    if header is None:
        raise FormatError(source, "header", "a header line such as t,surge,sway,heave,roll,pitch,yaw; the file has none")
    settings = _merged(_header_settings(meta, source, meta_lines), options, source)
    return _series(rows, _column_plan(header[1], settings, source, header[0]), settings, source, meta)


def _series(rows, plan: _Plan, settings: dict, source: str, meta: dict) -> ReferenceSeries:
    t_factor = TIME_UNITS[settings.get("time_unit", "s")]
    names, t_col = plan.names, plan.t_col
    t = np.empty(len(rows))
    motions = np.full((len(rows), 6), np.nan)
    for r, (lineno, fields) in enumerate(rows):
        if len(fields) != len(names):
            raise FormatError(source, f"line {lineno}", f"{len(names)} fields as in the header, got {len(fields)}")
        t[r] = parse_number(fields[t_col], source, f"line {lineno} column {names[t_col]}", False) * t_factor
        if r and t[r] <= t[r - 1]:
            raise FormatError(source, f"line {lineno} column {names[t_col]}",
                              f"a time after the previous row's {t[r - 1] / t_factor:g}, got {t[r] / t_factor:g}: "
                              "sort the file by time and remove repeated rows")
        for dof, (i, factor) in plan.dofs.items():
            motions[r, DOFS.index(dof)] = parse_number(fields[i], source, f"line {lineno} column {names[i]}", True) * factor
    if len(rows) < 2:
        raise FormatError(source, "", f"at least 2 data rows, got {len(rows)}")
    meta = {k: v for k, v in meta.items() if k not in _SETTINGS}
    if plan.ignored:
        meta["ignored_columns"] = plan.ignored
    return ReferenceSeries(t, motions, tuple(d for d in DOFS if d in plan.dofs), settings.get("scale"),
                           settings.get("model_scale"), source, meta)


def read_reference(path_or_file, options: ReferenceOptions | None = None) -> ReferenceSeries:
    """Read a reference CSV from a path or a text file object (see :func:`parse_reference`)."""
    if hasattr(path_or_file, "read"):
        text = path_or_file.read()
        source = str(getattr(path_or_file, "name", "<reference>"))
        if isinstance(text, bytes):
            try:
                text = text.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise FormatError(source, "", f"UTF-8 text, got undecodable bytes at offset {exc.start}") from None
        return parse_reference(text, source, options)
    text, source = read_text_file(Path(path_or_file))
    return parse_reference(text, source, options)
