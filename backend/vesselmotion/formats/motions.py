"""The motions file (CSV or JSON) <-> :class:`~vesselmotion.motion.series.MotionSeries`.

CSV (../shared/formats.md)::

    # scale: prototype (1:100 Froude)
    t,frame,surge,sway,heave,roll,pitch,yaw,rms_px,n_points,status
    0.0000,0,0.0,0.0,0.0,0.0,0.0,0.0,0.08,14,ok
    0.0400,1,,,,,,,,0,lost

Metadata (``series.meta`` and ``header_comments``) comes first as ``# key: value`` lines.
A frame whose status is not ``ok`` has empty motion and ``rms_px`` fields; a NaN value in
an ``ok`` row is written empty too: nothing is invented.

Precision written (fixed point, trailing zeros dropped): ``t`` 6 decimals (1 us; at least
4 are kept), metres 9 decimals (1 nm), degrees 7 decimals (1e-7 deg), ``rms_px``
4 decimals. JSON keeps full double precision, ``null`` for a missing value, and the
metadata with its types under ``"meta"``; CSV metadata reads back as text.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..motion.series import DOFS, MotionSeries
from ._fields import describe, expect_mapping, parse_json, parse_number, read_text_file

__all__ = ["CSV_COLUMNS", "write_motions", "read_motions", "motions_to_csv_lines", "motions_to_dict"]

CSV_COLUMNS = ("t", "frame", *DOFS, "rms_px", "n_points", "status")

_T_DECIMALS, _T_MIN_DECIMALS = 6, 4
_M_DECIMALS = 9
_DEG_DECIMALS = 7
_PX_DECIMALS = 4
_DOF_DECIMALS = (_M_DECIMALS,) * 3 + (_DEG_DECIMALS,) * 3


def _fixed(x: float, decimals: int, min_decimals: int = 1) -> str:
    """Fixed-point text with trailing zeros dropped (down to ``min_decimals``); NaN -> ""."""
    if not math.isfinite(x):
        return ""
    s = f"{x:.{decimals}f}"
    cut = len(s)
    keep = len(s) - decimals + min_decimals
    while cut > keep and s[cut - 1] == "0":
        cut -= 1
    s = s[:cut]
    return s[1:] if s.startswith("-") and not s.strip("-0.") else s


def _measured_values(series: MotionSeries) -> tuple[np.ndarray, np.ndarray]:
    """motions (N, 6) and rms_px (N,) with NaN wherever the frame is not "ok"."""
    ok = series.ok
    motions = np.where(ok[:, None], series.motions, np.nan)
    rms = np.where(ok, series.rms_px, np.nan)
    return motions, rms


def _merged_meta(series: MotionSeries, header_comments: Mapping | None) -> dict:
    meta = dict(series.meta)
    meta.update(header_comments or {})
    return meta


def _comment_lines(meta: Mapping) -> Iterator[str]:
    for key, value in meta.items():
        text = value if isinstance(value, str) else json.dumps(value, default=str)
        key = str(key)
        if ":" in key or "\n" in key or "\r" in key or "\n" in text or "\r" in text or not key.strip():
            raise ValueError(f"metadata {key!r}: keys must be non-empty without ':' and values one line")
        yield f"# {key}: {text}\n"


def _status_field(status: str) -> str:
    if "\n" in status or "\r" in status:
        raise ValueError(f"status must be one line, got {status!r}")
    if "," in status or '"' in status:
        return '"' + status.replace('"', '""') + '"'
    return status


def motions_to_csv_lines(series: MotionSeries, header_comments: Mapping | None = None) -> Iterator[str]:
    """The CSV file as lines (each ending in "\\n"): comments, header, one row per frame.

    Parameters
    ----------
    series : MotionSeries
    header_comments : mapping, optional
        Extra ``# key: value`` metadata lines, after (and overriding) ``series.meta``.
    """
    yield from _comment_lines(_merged_meta(series, header_comments))
    yield ",".join(CSV_COLUMNS) + "\n"
    motions, rms = _measured_values(series)
    for i in range(len(series)):
        dofs = ",".join(_fixed(float(v), d) for v, d in zip(motions[i], _DOF_DECIMALS))
        yield (f"{_fixed(float(series.t_s[i]), _T_DECIMALS, _T_MIN_DECIMALS)},{int(series.frame[i])},"
               f"{dofs},{_fixed(float(rms[i]), _PX_DECIMALS)},{int(series.n_points[i])},"
               f"{_status_field(series.status[i])}\n")


def _json_floats(a: np.ndarray) -> list:
    return [float(v) if math.isfinite(v) else None for v in a.tolist()]


def motions_to_dict(series: MotionSeries, header_comments: Mapping | None = None) -> dict:
    """The JSON form: ``{"meta": {...}, "t": [...], "frame": [...], "surge": [...], ...}``."""
    motions, rms = _measured_values(series)
    out: dict = {"meta": _merged_meta(series, header_comments)}
    out["t"] = _json_floats(series.t_s)
    out["frame"] = [int(v) for v in series.frame]
    for j, name in enumerate(DOFS):
        out[name] = _json_floats(motions[:, j])
    out["rms_px"] = _json_floats(rms)
    out["n_points"] = [int(v) for v in series.n_points]
    out["status"] = list(series.status)
    return out


def write_motions(path_or_file, series: MotionSeries, fmt: str = "csv",
                  header_comments: Mapping | None = None) -> None:
    """Write a motions file.

    Parameters
    ----------
    path_or_file : str, Path or text file object
    series : MotionSeries
    fmt : {"csv", "json"}
    header_comments : mapping, optional
        Extra metadata (``# key: value`` lines in CSV, entries of ``"meta"`` in JSON).
    """
    if fmt not in ("csv", "json"):
        raise ValueError(f"fmt must be 'csv' or 'json', got {fmt!r}")
    if hasattr(path_or_file, "write"):
        _write_to(path_or_file, series, fmt, header_comments)
        return
    with open(path_or_file, "w", encoding="utf-8", newline="") as fh:
        _write_to(fh, series, fmt, header_comments)


def _write_to(fh, series: MotionSeries, fmt: str, header_comments: Mapping | None) -> None:
    if fmt == "json":
        json.dump(motions_to_dict(series, header_comments), fh, allow_nan=False)
        fh.write("\n")
    else:
        fh.writelines(motions_to_csv_lines(series, header_comments))


def read_motions(path_or_file) -> MotionSeries:
    """Read a motions file written by :func:`write_motions` (or by hand).

    JSON when the name ends in ``.json`` or the content starts with ``{``, else CSV.
    CSV: ``# key: value`` comments become ``meta`` (as text); the header must name every
    column of :data:`CSV_COLUMNS` (any order, extra columns ignored); empty motion or
    ``rms_px`` fields are NaN, an empty ``n_points`` is 0.

    Raises
    ------
    FormatError
        Naming the file, the line and the column at fault.
    """
    if hasattr(path_or_file, "read"):
        text, source = path_or_file.read(), str(getattr(path_or_file, "name", "<motions>"))
        suffix = Path(source).suffix.lower()
    else:
        text, source = read_text_file(path_or_file)
        suffix = Path(path_or_file).suffix.lower()
    if suffix == ".json" or (suffix != ".csv" and text.lstrip().startswith("{")):
        return _from_json(parse_json(text, source), source)
    return _from_csv(text, source)


def _header_index(fields: list[str], source: str, lineno: int) -> dict[str, int]:
    names = [f.strip() for f in fields]
    field = f"line {lineno} (header)"
    dup = sorted({n for n in names if names.count(n) > 1 and n in CSV_COLUMNS})
    if dup:
        raise FormatError(source, field, f"each column once; repeated: {', '.join(dup)}")
    missing = [c for c in CSV_COLUMNS if c not in names]
    if missing:
        raise FormatError(source, field, f"the columns {','.join(CSV_COLUMNS)}; missing: {', '.join(missing)}")
    return {c: names.index(c) for c in CSV_COLUMNS}


class _Rows:
    """Column accumulators of the CSV reader."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.frame: list[int] = []
        self.motions: list[list[float]] = []
        self.rms: list[float] = []
        self.n_points: list[int] = []
        self.status: list[str] = []


def _integer(text: str, source: str, where: str, empty_value: int | None) -> int:
    text = text.strip()
    if not text and empty_value is not None:
        return empty_value
    try:
        return int(text)
    except ValueError:
        raise FormatError(source, where, f"an integer, got {text!r}") from None


def _add_row(rows: _Rows, fields: list[str], idx: dict[str, int], source: str, lineno: int) -> None:
    def where(col: str) -> str:
        return f"line {lineno} column {col}"

    rows.t.append(parse_number(fields[idx["t"]], source, where("t"), empty_ok=False))
    rows.frame.append(_integer(fields[idx["frame"]], source, where("frame"), None))
    rows.motions.append([parse_number(fields[idx[c]], source, where(c), empty_ok=True) for c in DOFS])
    rows.rms.append(parse_number(fields[idx["rms_px"]], source, where("rms_px"), empty_ok=True))
    rows.n_points.append(_integer(fields[idx["n_points"]], source, where("n_points"), 0))
    status = fields[idx["status"]].strip()
    if not status:
        raise FormatError(source, where("status"),
                          "'ok' or the reason the frame has no measurement, got an empty field")
    rows.status.append(status)


def _from_csv(text: str, source: str) -> MotionSeries:
    meta: dict[str, str] = {}
    idx: dict[str, int] | None = None
    n_cols = 0
    rows = _Rows()
    for lineno, line in enumerate(io.StringIO(text, newline=None), start=1):
        s = line.rstrip("\n")
        if not s.strip():
            continue
        if s.lstrip().startswith("#"):
            key, sep, value = s.lstrip()[1:].partition(":")
            if sep and key.strip():
                meta[key.strip()] = value.strip()
            continue
        fields = next(csv.reader([s]))
        if idx is None:
            idx, n_cols = _header_index(fields, source, lineno), len(fields)
            continue
        if len(fields) != n_cols:
            raise FormatError(source, f"line {lineno}", f"{n_cols} comma-separated fields as in the header, "
                                                        f"got {len(fields)}")
        _add_row(rows, fields, idx, source, lineno)
    if idx is None:
        raise FormatError(source, "header", f"a header line {','.join(CSV_COLUMNS)}; the file has none")
    return MotionSeries(t_s=np.array(rows.t, dtype=float), frame=np.array(rows.frame, dtype=np.int64),
                        motions=np.array(rows.motions, dtype=float).reshape(-1, 6),
                        rms_px=np.array(rows.rms, dtype=float), n_points=np.array(rows.n_points, dtype=np.int64),
                        status=tuple(rows.status), meta=meta)


def _json_column(d: Mapping, key: str, n: int | None, source: str) -> list:
    if key not in d:
        raise FormatError(source, key, "required column is missing")
    col = d[key]
    if not isinstance(col, list):
        raise FormatError(source, key, f"expected a list, got {describe(col)}")
    if n is not None and len(col) != n:
        raise FormatError(source, key, f"expected {n} values (as many as t), got {len(col)}")
    return col


def _json_numbers(col: Iterable, key: str, source: str, nullable: bool, integer: bool = False) -> list:
    out = []
    for i, v in enumerate(col):
        if v is None and nullable:
            out.append(math.nan)
            continue
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or (integer and float(v) != int(v)):
            what = "an integer" if integer else "a finite number" + (" or null" if nullable else "")
            raise FormatError(source, f"{key}[{i}]", f"{what}, got {describe(v)}")
        out.append(v)
    return out


def _from_json(d, source: str) -> MotionSeries:
    d = expect_mapping(d, source, "")
    t = _json_numbers(_json_column(d, "t", None, source), "t", source, False)
    n = len(t)

    def numbers(key: str, nullable: bool, integer: bool = False) -> list:
        return _json_numbers(_json_column(d, key, n, source), key, source, nullable, integer)

    frame = np.array(numbers("frame", False, True), dtype=np.int64)
    motions = np.array([numbers(c, True) for c in DOFS], dtype=float).reshape(6, n).T
    status = _json_column(d, "status", n, source)
    for i, s in enumerate(status):
        if not isinstance(s, str) or not s.strip():
            raise FormatError(source, f"status[{i}]", f"'ok' or a reason, got {describe(s)}")
    meta = d.get("meta")
    meta = {} if meta is None else dict(expect_mapping(meta, source, "meta"))
    return MotionSeries(t_s=np.array(t, dtype=float), frame=frame,
                        motions=motions, rms_px=np.array(numbers("rms_px", True), dtype=float),
                        n_points=np.array(numbers("n_points", False, True), dtype=np.int64),
                        status=tuple(status), meta=meta)
