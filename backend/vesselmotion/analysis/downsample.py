"""Downsampling a motion record for plots: extremes kept, gaps never bridged.

A record is ``t_s`` (s, ascending) and one motion (m or deg) per sample, with a mask of
the samples that hold a measurement (``status == "ok"``). Three pieces:

- :func:`gap_spans`: the open intervals ``(a, b)`` without a measurement. ``a`` and ``b``
  are the times of the measured samples on either side of a run of unmeasured rows
  (``lost``, ``no_signal``...) or of a time step longer than ``max_step_s`` (frames that
  never arrived); a run at the start or end of the record is bounded by its first or
  last row instead.
- :func:`select_indices`: at most ``n_out`` samples: the minimum and the maximum of each
  of ``n_out // 4`` equal-time buckets (so every bucket's extremes, and the record's, are
  kept exactly), the first and the last sample, and MinMaxLTTB's choice (``tsdownsample``)
  for the rest, which keeps the shape of the line between the extremes.
- :func:`breaks_between`: where a line drawn through the selected samples would cross a
  gap; the API puts a ``null`` there, so a gap is never drawn as a joined line.

:func:`summarise_blocks` reduces a record to fixed-length time blocks (per block: rows,
first and last times, the hull of the gaps inside it, and each motion's minimum and
maximum with their times). A store of such blocks answers a day-long plot without
reading every sample, with the same extremes. Pure numpy (and tsdownsample).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tsdownsample import MinMaxLTTBDownsampler

__all__ = ["GAP_PERIODS", "Spans", "gap_spans", "merge_spans", "breaks_between",
           "select_indices", "bucket_edges", "BlockSummary", "summarise_blocks"]

#: A time step longer than this many sample periods is a gap (frames that never came).
GAP_PERIODS = 3.0
#: Share of ``n_out`` given to bucket extremes (2 per bucket): n_out // 4 buckets.
_BUCKET_SHARE = 4


@dataclass(frozen=True)
class Spans:
    """Open time intervals ``(start_s[i], end_s[i])`` without a measurement, seconds."""

    start_s: np.ndarray
    end_s: np.ndarray

    def __post_init__(self) -> None:
        a = np.asarray(self.start_s, dtype=float).reshape(-1)
        b = np.asarray(self.end_s, dtype=float).reshape(-1)
        if a.shape != b.shape:
            raise ValueError(f"start_s and end_s must have the same length, got {a.size} "
                             f"and {b.size}")
        object.__setattr__(self, "start_s", a)
        object.__setattr__(self, "end_s", b)

    def __len__(self) -> int:
        return int(self.start_s.size)

    @classmethod
    def empty(cls) -> Spans:
        return cls(np.empty(0), np.empty(0))

    @classmethod
    def concat(cls, parts: list[Spans]) -> Spans:
        """All spans of ``parts`` (not merged)."""
        if not parts:
            return cls.empty()
        return cls(np.concatenate([p.start_s for p in parts]),
                   np.concatenate([p.end_s for p in parts]))


def gap_spans(t_s: np.ndarray, valid: np.ndarray, max_step_s: float) -> Spans:
    """The gaps of a record (module docstring), in time order, disjoint.

    Parameters
    ----------
    t_s : ndarray (n,)
        Sample times, seconds, ascending.
    valid : ndarray (n,) of bool
        True where the sample holds a measurement.
    max_step_s : float
        Longest step between consecutive measured samples that is not a gap, seconds.
    """
    t = np.asarray(t_s, dtype=float)
    vi = np.flatnonzero(np.asarray(valid, dtype=bool))
    if t.size == 0:
        return Spans.empty()
    if vi.size == 0:
        return Spans(t[:1], t[-1:])
    tv = t[vi]
    inner = (np.diff(vi) > 1) | (np.diff(tv) > max_step_s)
    starts, ends = [tv[:-1][inner]], [tv[1:][inner]]
    if vi[0] > 0:
        starts.insert(0, t[:1])
        ends.insert(0, tv[:1])
    if vi[-1] < t.size - 1:
        starts.append(tv[-1:])
        ends.append(t[-1:])
    return Spans(np.concatenate(starts), np.concatenate(ends))


def merge_spans(spans: Spans) -> Spans:
    """The union of (possibly overlapping) open intervals as sorted disjoint intervals.

    Intervals that only touch (one ends where the next starts) stay apart: the sample at
    that instant is measured.
    """
    if len(spans) == 0:
        return spans
    order = np.argsort(spans.start_s, kind="stable")
    a, b = spans.start_s[order], spans.end_s[order]
    # A new interval begins where its start is not inside the reach of all earlier ones.
    reach = np.maximum.accumulate(b)
    new = np.ones(a.size, dtype=bool)
    new[1:] = a[1:] >= reach[:-1]
    return Spans(a[new], np.maximum.reduceat(b, np.flatnonzero(new)))


def breaks_between(t_points_s: np.ndarray, spans: Spans) -> np.ndarray:
    """``out[k]`` is True when a gap overlaps the open interval between points k and k+1.

    ``spans`` must be disjoint and sorted (:func:`merge_spans`). For exact gaps (whose
    bounds are measured samples) "overlaps" is the same as "lies between"; for a block's
    gap hull, which may contain measured samples, it is the conservative choice.
    """
    t = np.asarray(t_points_s, dtype=float)
    if t.size < 2 or len(spans) == 0:
        return np.zeros(max(t.size - 1, 0), dtype=bool)
    # The first gap that ends after point k; it breaks the line if it starts before k+1.
    k = np.searchsorted(spans.end_s, t[:-1], side="right")
    inside = k < len(spans)
    out = np.zeros(t.size - 1, dtype=bool)
    out[inside] = spans.start_s[k[inside]] < t[1:][inside]
    return out


def bucket_edges(t0_s: float, t1_s: float, n_buckets: int, align_s: float | None = None
                 ) -> np.ndarray:
    """``n_buckets + 1`` edges over [t0, t1]; inner edges rounded to multiples of ``align_s``.

    Rounding the edges to block boundaries lets a store of block summaries keep every
    bucket's extremes exactly (each block then lies in one bucket).
    """
    edges = np.linspace(t0_s, t1_s, max(int(n_buckets), 1) + 1)
    if align_s:
        inner = np.round(edges[1:-1] / align_s) * align_s
        edges = np.unique(np.concatenate([[t0_s], np.clip(inner, t0_s, t1_s), [t1_s]]))
    return edges


def _first_where(mask: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Per group (starting at ``starts``) the index of its first True; the group must have one."""
    hits = np.flatnonzero(mask)
    return hits[np.searchsorted(hits, starts)]


def _group_extremes(y: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of each contiguous group's first minimum and first maximum (finite ``y``)."""
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    counts = np.diff(np.append(starts, y.size))
    return (_first_where(y == np.repeat(lo, counts), starts),
            _first_where(y == np.repeat(hi, counts), starts))


def select_indices(t_s: np.ndarray, y: np.ndarray, n_out: int,
                   align_s: float | None = None) -> np.ndarray:
    """Indices (ascending) of at most ``n_out`` samples to plot (module docstring).

    Parameters
    ----------
    t_s : ndarray (n,)
        Times, seconds, ascending; only measured samples (no NaN in ``y``).
    y : ndarray (n,)
        One motion, finite.
    n_out : int
        Most samples returned (>= 4); all of them when ``n <= n_out``.
    align_s : float, optional
        Round the buckets' inner edges to multiples of this (see :func:`bucket_edges`).
    """
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(y, dtype=float)
    if t.shape != v.shape or t.ndim != 1:
        raise ValueError(f"t_s and y must be 1-D of one length, got {t.shape} and {v.shape}")
    if n_out < 4:
        raise ValueError(f"n_out must be >= 4 (first, last and a bucket's extremes), got {n_out}")
    if t.size <= n_out:
        return np.arange(t.size)
    n_buckets = max(n_out // _BUCKET_SHARE, 1)
    edges = bucket_edges(float(t[0]), float(t[-1]), n_buckets, align_s)
    bucket = np.searchsorted(edges[1:-1], t, side="right")
    starts = np.flatnonzero(np.diff(bucket, prepend=-1))
    lo, hi = _group_extremes(v, starts)
    n_shape = n_out - 2 * starts.size
    chosen = [lo, hi, np.array([0, t.size - 1])]
    if n_shape >= 3:
        shape = MinMaxLTTBDownsampler().downsample(t, v, n_out=n_shape)
        chosen.append(np.asarray(shape, dtype=np.int64))
    return np.unique(np.concatenate(chosen))


@dataclass(frozen=True)
class BlockSummary:
    """Per time block ``[block * block_s, (block + 1) * block_s)`` of a record.

    Attributes
    ----------
    block : ndarray (m,) of int
        Block numbers (``floor(t / block_s)``), ascending.
    n_rows, n_valid : ndarray (m,) of int
        Rows, and rows holding a measurement.
    t_first_s, t_last_s : ndarray (m,)
        First and last row times (any status).
    valid_first_s, valid_last_s : ndarray (m,)
        First and last measured times (NaN without one).
    gap_start_s, gap_end_s : ndarray (m,)
        Hull of the gaps whose both ends lie in the block (NaN: none); gaps reaching
        over a block boundary are found from neighbouring blocks' first/last times.
    gap_longest_s : ndarray (m,)
        Longest of those gaps, seconds (NaN: none).
    minimum, maximum, t_min_s, t_max_s : ndarray (m, k)
        Per motion column: extremes of the measured samples and their first times
        (NaN without a finite value).
    """

    block: np.ndarray
    n_rows: np.ndarray
    n_valid: np.ndarray
    t_first_s: np.ndarray
    t_last_s: np.ndarray
    valid_first_s: np.ndarray
    valid_last_s: np.ndarray
    gap_start_s: np.ndarray
    gap_end_s: np.ndarray
    gap_longest_s: np.ndarray
    minimum: np.ndarray
    maximum: np.ndarray
    t_min_s: np.ndarray
    t_max_s: np.ndarray


def _per_group_extreme_times(t: np.ndarray, col: np.ndarray, ok: np.ndarray,
                             starts: np.ndarray) -> tuple[np.ndarray, ...]:
    counts = np.diff(np.append(starts, t.size))
    has = np.add.reduceat(ok.astype(np.int64), starts) > 0
    lo = np.minimum.reduceat(np.where(ok, col, np.inf), starts)
    hi = np.maximum.reduceat(np.where(ok, col, -np.inf), starts)
    t_lo = np.full(starts.size, np.nan)
    t_hi = np.full(starts.size, np.nan)
    if has.any():
        i_lo = _first_where(ok & (col == np.repeat(lo, counts)), starts[has])
        i_hi = _first_where(ok & (col == np.repeat(hi, counts)), starts[has])
        t_lo[has], t_hi[has] = t[i_lo], t[i_hi]
    return np.where(has, lo, np.nan), np.where(has, hi, np.nan), t_lo, t_hi


def _gap_hulls(t: np.ndarray, valid: np.ndarray, block: np.ndarray, ids: np.ndarray,
               max_step_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per block: hull start, hull end and longest length of the gaps inside it."""
    hull_a = np.full(ids.size, np.nan)
    hull_b = np.full(ids.size, np.nan)
    longest = np.full(ids.size, np.nan)
    spans = gap_spans(t, valid, max_step_s)
    if len(spans) == 0:
        return hull_a, hull_b, longest
    row_a = np.searchsorted(t, spans.start_s, side="left")
    row_b = np.searchsorted(t, spans.end_s, side="left")
    # Interior gaps are bounded by measured samples (not by the record's first or last
    # row) of one block.
    inner = valid[row_a] & valid[row_b] & (block[row_a] == block[row_b])
    if inner.any():
        where = np.searchsorted(ids, block[row_a[inner]])
        a, b = spans.start_s[inner], spans.end_s[inner]
        np.fmin.at(hull_a, where, a)
        np.fmax.at(hull_b, where, b)
        np.fmax.at(longest, where, b - a)
    return hull_a, hull_b, longest


def summarise_blocks(t_s: np.ndarray, values: np.ndarray, valid: np.ndarray, block_s: float,
                     max_step_s: float) -> BlockSummary:
    """Block summaries of a record (see :class:`BlockSummary`).

    Parameters
    ----------
    t_s : ndarray (n,)
        Times, seconds, ascending.
    values : ndarray (n, k)
        Motion columns (m or deg), NaN where not measured.
    valid : ndarray (n,) of bool
        Rows holding a measurement (status "ok").
    block_s : float
        Block length, seconds.
    max_step_s : float
        Longest step between measured samples that is not a gap (:func:`gap_spans`).
    """
    t = np.asarray(t_s, dtype=float)
    vals = np.asarray(values, dtype=float)
    vals = vals.reshape(t.size, vals.shape[-1] if vals.ndim == 2 else -1)
    ok = np.asarray(valid, dtype=bool)
    if t.size == 0:
        none, cols = np.empty(0), np.empty((0, vals.shape[1]))
        counts = np.empty(0, np.int64)
        return BlockSummary(counts, counts, counts, none, none, none, none, none, none, none,
                            cols, cols, cols, cols)
    block = np.floor(t / block_s).astype(np.int64)
    starts = np.flatnonzero(np.diff(block, prepend=block[0] - 1))
    ends = np.append(starts[1:], t.size) - 1
    n_valid = np.add.reduceat(ok.astype(np.int64), starts)
    v_first = np.minimum.reduceat(np.where(ok, t, np.inf), starts)
    v_last = np.maximum.reduceat(np.where(ok, t, -np.inf), starts)
    hull_a, hull_b, longest = _gap_hulls(t, ok, block, block[starts], max_step_s)
    extremes = [_per_group_extreme_times(t, vals[:, j], ok & np.isfinite(vals[:, j]), starts)
                for j in range(vals.shape[1])]
    lo, hi, t_lo, t_hi = (np.column_stack([e[i] for e in extremes]) for i in range(4))
    has = n_valid > 0
    return BlockSummary(
        block=block[starts], n_rows=np.diff(np.append(starts, t.size)), n_valid=n_valid,
        t_first_s=t[starts], t_last_s=t[ends],
        valid_first_s=np.where(has, v_first, np.nan), valid_last_s=np.where(has, v_last, np.nan),
        gap_start_s=hull_a, gap_end_s=hull_b, gap_longest_s=longest,
        minimum=lo, maximum=hi, t_min_s=t_lo, t_max_s=t_hi)
