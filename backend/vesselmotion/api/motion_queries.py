"""Motion queries behind ``GET /sources/{id}/motions`` and ``/berths/{id}/motions``.

A query names a time range (the source's clock, or prototype time), the dofs, the scale
and optionally ``points``: the most samples per dof to return (``analysis.downsample``:
every bucket's minimum and maximum, first and last, MinMaxLTTB between them).

Where the samples come from:

- **raw** rows (one plain SELECT into numpy) when no ``points`` is asked, or when the
  range holds at most :data:`RAW_ROWS_FOR_POINTS` rows;
- otherwise the **min/max pyramid** (``motion_sample_blocks``) at the coarsest level that
  still has at least ``points`` whole blocks in the range: each block gives its minimum and
  maximum (with their times), and the first and last block of the range are read raw so
  that the first and last samples are exact. The downsampler's buckets are then aligned to
  the blocks, so each bucket's extremes are the raw data's extremes, exactly.

Gaps (runs of rows without a measurement, and steps longer than ``GAP_PERIODS`` sample
periods) are returned as a list and as ``null`` separators in the series: a line is never
drawn across one. From raw rows they are exact; from blocks a gap inside a block is
reported as the hull of that block's gaps (``gaps_exact`` false), never smaller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from fastapi import HTTPException
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from ..analysis.downsample import Spans, breaks_between, gap_spans, merge_spans, select_indices
from ..db.models import BLOCK_LEVELS_S, Source
from ..db.repositories import sample_blocks as blocks
from ..db.repositories.samples import count_samples, time_span
from ..motion.froude import length_factor, time_factor
from ..motion.series import DOFS, TRANSLATION_DOFS

__all__ = ["MotionQuery", "Scaling", "DofPoints", "MotionAnswer", "query_motions", "scaling_of",
           "resolved_range", "RAW_ROWS_FOR_POINTS", "MAX_RAW_ROWS"]

#: Up to this many rows in the range, a downsampled answer is computed from the raw rows.
RAW_ROWS_FOR_POINTS = 150_000
#: Most rows a query without ``points`` returns (use the CSV/Parquet export beyond).
MAX_RAW_ROWS = 200_000


@dataclass(frozen=True)
class MotionQuery:
    """``[t0_s, t1_s)`` (None: the source's first/last sample) in the answer's time base."""

    t0_s: float | None = None
    t1_s: float | None = None
    dofs: tuple[str, ...] = DOFS
    points: int | None = None
    prototype: bool = False


@dataclass(frozen=True)
class Scaling:
    """Stored (model) values -> answer values: Froude factors about ``t_origin_s``."""

    scale: float
    t_origin_s: float
    prototype: bool

    @property
    def label(self) -> str:
        return f"prototype (1:{self.scale:g} Froude)" if self.prototype else "model"

    def t_out(self, t_s: np.ndarray | float) -> np.ndarray | float:
        if not self.prototype:
            return t_s
        return self.t_origin_s + (np.asarray(t_s) - self.t_origin_s) * time_factor(self.scale)

    def t_in(self, t_s: float | None) -> float | None:
        """An answer time back to the stored clock."""
        if t_s is None or not self.prototype:
            return t_s
        return self.t_origin_s + (t_s - self.t_origin_s) / time_factor(self.scale)

    def value_factor(self, dof: str) -> float:
        return length_factor(self.scale) if self.prototype and dof in TRANSLATION_DOFS else 1.0


def scaling_of(session: Session, source: Source, vessel_scale: float,
               prototype: bool) -> Scaling:
    """The scaling of a source: times about 0 for a recording (as the CLI's files), about
    the first sample for a stream (whose clock is the wall clock)."""
    origin = 0.0
    if prototype and source.kind == "stream":
        span = time_span(session, source.id)
        origin = span[0] if span else 0.0
    return Scaling(float(vessel_scale or 1.0), origin, prototype)


@dataclass(frozen=True)
class DofPoints:
    """Selected samples of one dof; ``breaks[k]``: a gap lies between points k and k+1."""

    t_s: np.ndarray
    values: np.ndarray
    breaks: np.ndarray

    def as_lists(self) -> tuple[list[float | None], list[float | None]]:
        """(t, values) with ``None`` at every gap (plotting libraries break lines there)."""
        t, v = self.t_s.tolist(), self.values.tolist()
        if not self.breaks.any():
            return t, v
        cut = np.flatnonzero(self.breaks) + 1
        t_out: list[float | None] = []
        v_out: list[float | None] = []
        prev = 0
        for c in cut.tolist():
            t_out += t[prev:c] + [None]
            v_out += v[prev:c] + [None]
            prev = c
        return t_out + t[prev:], v_out + v[prev:]


@dataclass(frozen=True)
class MotionAnswer:
    """What a motion query found (answer scale and time base)."""

    source_id: int
    t0_s: float | None
    t1_s: float | None
    resolution: str
    block_s: float | None
    n_samples: int
    series: dict[str, DofPoints]
    gaps: Spans
    gaps_exact: bool
    scale: str


def resolved_range(session: Session, source_id: int, t0_s: float | None, t1_s: float | None,
                   sc: Scaling) -> tuple[float, float] | None:
    """[t0, t1) of a query (answer time base) in the stored clock, bounded by the source's
    samples; None when it has none there."""
    span = time_span(session, source_id)
    if span is None:
        return None
    t0 = sc.t_in(t0_s)
    t1 = sc.t_in(t1_s)
    lo = span[0] if t0 is None else max(t0, span[0])
    after_last = math.nextafter(span[1], math.inf)
    hi = after_last if t1 is None else min(t1, after_last)
    return (lo, hi) if hi > lo else None


def query_motions(session: Session, source: Source, vessel_scale: float,
                  q: MotionQuery) -> MotionAnswer:
    """Answer a motion query for one source (module docstring).

    Raises
    ------
    HTTPException
        422 when no ``points`` is given and the range holds more than MAX_RAW_ROWS rows.
    """
    connection = session.connection()
    sc = scaling_of(session, source, vessel_scale, q.prototype)
    window = resolved_range(session, source.id, q.t0_s, q.t1_s, sc)
    if window is None:
        empty = DofPoints(np.empty(0), np.empty(0), np.empty(0, bool))
        return MotionAnswer(source.id, q.t0_s, q.t1_s, "raw", None, 0,
                            {d: empty for d in q.dofs}, Spans.empty(), True, sc.label)
    t0, t1 = window
    max_step = blocks.max_step_s(blocks.sample_period_s(connection, source.id, source.fps))
    estimate = blocks.rows_estimate(connection, source.id, t0, t1)
    level = _level(t0, t1, q.points) if q.points and estimate > RAW_ROWS_FOR_POINTS else None
    if q.points is None and estimate > MAX_RAW_ROWS:
        n = count_samples(session, source.id, t0, t1)
        if n > MAX_RAW_ROWS:
            raise HTTPException(422, f"the range holds {n} samples, more than {MAX_RAW_ROWS}: "
                                     "ask for points=N (e.g. 2000), narrow t0_s/t1_s, or "
                                     "download motions.csv or motions.parquet")
    if level is None:
        found = _from_raw(connection, source.id, (t0, t1), q, max_step)
    else:
        found = _from_blocks(connection, source.id, (t0, t1, level), q, max_step)
    series, gaps, n_samples, exact = found
    scaled = {d: DofPoints(np.asarray(sc.t_out(p.t_s), dtype=float),
                           p.values * sc.value_factor(d), p.breaks) for d, p in series.items()}
    gaps_out = Spans(np.asarray(sc.t_out(gaps.start_s)), np.asarray(sc.t_out(gaps.end_s)))
    resolution = "raw" if level is None else f"blocks of {BLOCK_LEVELS_S[level]:g} s"
    return MotionAnswer(source.id, float(sc.t_out(t0)), float(sc.t_out(t1)), resolution,
                        None if level is None else BLOCK_LEVELS_S[level], n_samples, scaled,
                        gaps_out, exact, sc.label)


def _level(t0: float, t1: float, points: int) -> int | None:
    """The coarsest level with at least ``points`` whole blocks (plus the two read raw)."""
    for level in range(len(BLOCK_LEVELS_S) - 1, -1, -1):
        size = BLOCK_LEVELS_S[level]
        if math.floor(t1 / size) - math.ceil(t0 / size) - 2 >= points:
            return level
    return None


def _pick(t: np.ndarray, v: np.ndarray, points: int | None, spans: Spans,
          align_s: float | None, edges: bool = False) -> DofPoints:
    """The samples to answer; with ``edges``, the samples bounding each gap too, when there
    are few gaps (at most points/8), so that a plot breaks exactly where the gap is."""
    finite = np.isfinite(v)
    t, v = t[finite], v[finite]
    if points is not None and t.size > points:
        bounds = np.empty(0, dtype=np.int64)
        if edges and 0 < len(spans) <= points // 8:
            ends = np.concatenate([spans.start_s, spans.end_s])
            at = np.minimum(np.searchsorted(t, ends), t.size - 1)
            bounds = np.unique(at[t[at] == ends])  # a bound that is a measured sample
        chosen = select_indices(t, v, points - bounds.size, align_s)
        chosen = np.union1d(chosen, bounds)
        t, v = t[chosen], v[chosen]
    return DofPoints(t, v, breaks_between(t, spans))


def _from_raw(connection: Connection, source_id: int, window: tuple[float, float],
              q: MotionQuery, max_step: float) -> tuple[dict[str, DofPoints], Spans, int, bool]:
    raw = blocks.raw_columns(connection, source_id, window[0], window[1], q.dofs)
    spans = merge_spans(gap_spans(raw.t_s, raw.valid, max_step))
    values = np.where(raw.valid[:, None], raw.values, np.nan)
    series = {d: _pick(raw.t_s, values[:, j], q.points, spans, None, edges=True)
              for j, d in enumerate(q.dofs)}
    return series, spans, int(raw.t_s.size), True


@dataclass(frozen=True)
class _Parts:
    """Consecutive pieces of the range (raw head, blocks, raw tail) with their bounds."""

    t_first: np.ndarray
    t_last: np.ndarray
    valid_first: np.ndarray
    valid_last: np.ndarray
    n_valid: np.ndarray


def _raw_part(raw: blocks.RawColumns) -> tuple[float, float, float, float, int]:
    if raw.t_s.size == 0:
        return (math.nan,) * 4 + (0,)
    tv = raw.t_s[raw.valid]
    if tv.size == 0:
        return raw.t_s[0], raw.t_s[-1], math.nan, math.nan, 0
    return raw.t_s[0], raw.t_s[-1], tv[0], tv[-1], int(tv.size)


def _between_parts(p: _Parts, max_step: float) -> Spans:
    """Gaps that reach from one part into the next (or over parts without a measurement)."""
    present = np.flatnonzero(p.n_valid > 0)
    if present.size < 2:
        return Spans.empty()
    a, b = present[:-1], present[1:]
    skipped = (b - a) > 1  # parts between with rows but no measurement
    tail_bad = p.t_last[a] > p.valid_last[a]
    head_bad = p.t_first[b] < p.valid_first[b]
    long_step = (p.valid_first[b] - p.valid_last[a]) > max_step
    gap = skipped | tail_bad | head_bad | long_step
    return Spans(p.valid_last[a][gap], p.valid_first[b][gap])


def _from_blocks(connection: Connection, source_id: int, where: tuple[float, float, int],
                 q: MotionQuery, max_step: float) -> tuple[dict[str, DofPoints], Spans, int, bool]:
    t0, t1, level = where
    size = BLOCK_LEVELS_S[level]
    first, last = math.ceil(t0 / size) + 1, math.floor(t1 / size) - 1
    head = blocks.raw_columns(connection, source_id, t0, first * size, q.dofs)
    tail = blocks.raw_columns(connection, source_id, last * size, t1, q.dofs)
    summary = blocks.read_blocks(connection, source_id, level, first, last, q.dofs)
    parts = [_raw_part(head)] + list(zip(summary.t_first_s, summary.t_last_s,
                                         summary.valid_first_s, summary.valid_last_s,
                                         summary.n_valid)) + [_raw_part(tail)]
    cols = [np.array(c, dtype=float) for c in zip(*parts)]
    between = _between_parts(_Parts(*cols[:4], cols[4].astype(np.int64)), max_step)
    hull = np.isfinite(summary.gap_start_s)
    spans = merge_spans(Spans.concat([
        gap_spans(head.t_s, head.valid, max_step), gap_spans(tail.t_s, tail.valid, max_step),
        Spans(summary.gap_start_s[hull], summary.gap_end_s[hull]), between]))
    series = {}
    for j, dof in enumerate(q.dofs):
        t = np.concatenate([head.t_s[head.valid], summary.t_min_s[:, j], summary.t_max_s[:, j],
                            tail.t_s[tail.valid]])
        v = np.concatenate([head.values[head.valid, j], summary.minimum[:, j],
                            summary.maximum[:, j], tail.values[tail.valid, j]])
        keep = np.isfinite(t) & np.isfinite(v)
        t, index = np.unique(t[keep], return_index=True)
        series[dof] = _pick(t, v[keep][index], q.points, spans, size)
    n = int(head.t_s.size + tail.t_s.size + summary.n_rows.sum())
    return series, spans, n, not hull.any()
