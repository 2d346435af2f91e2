"""Regular time grids for records with gaps: the one place where the analysis resamples.

Motions files keep every frame and mark unmeasured ones with NaN (nothing is invented in
the file). Spectra, cross-correlation and comparison need values on a regular grid; here
a record is put on one by **linear interpolation between measured samples**, and a grid
point is left NaN wherever the measured samples on either side of it are more than
``max_gap_s`` apart, so that only short gaps (a lost frame or two) are bridged. Analyses
then work on the runs of finite grid values (:func:`finite_runs`).
"""

from __future__ import annotations

import numpy as np

from .errors import AnalysisError

__all__ = ["median_step_s", "default_max_gap_s", "interpolate_at", "uniform_grid", "finite_runs"]


def median_step_s(t_s: np.ndarray) -> float:
    """Median time step of a record, s (its nominal sampling interval).

    Raises
    ------
    AnalysisError
        With fewer than two samples, or times that do not increase.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    if t.size < 2:
        raise AnalysisError(f"a record needs at least 2 samples, got {t.size}")
    steps = np.diff(t)
    if not np.all(np.isfinite(steps)) or np.any(steps <= 0):
        raise AnalysisError("sample times must be finite and strictly increasing; sort the file by t "
                            "and remove repeated times")
    return float(np.median(steps))


def default_max_gap_s(dt_s: float) -> float:
    """Longest gap bridged by interpolation by default: 2.5 sampling intervals (two lost frames)."""
    return 2.5 * dt_s


def interpolate_at(t_s: np.ndarray, x: np.ndarray, t_new_s: np.ndarray,
                   max_gap_s: float) -> np.ndarray:
    """Values of ``x`` (N,) or (N, K) at ``t_new_s`` (M,), linearly between measured samples.

    A column's value at ``t_new`` is NaN when ``t_new`` is outside that column's measured
    span or when its measured neighbours are more than ``max_gap_s`` apart (module docstring).
    A new time within 1e-9 s of a measured sample takes that sample's value.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    tn = np.asarray(t_new_s, dtype=float).reshape(-1)
    arr = np.asarray(x, dtype=float)
    cols = arr.reshape(t.size, -1)
    out = np.full((tn.size, cols.shape[1]), np.nan)
    for k in range(cols.shape[1]):
        ok = np.isfinite(cols[:, k])
        if np.count_nonzero(ok) < 2:
            continue
        tk, xk = t[ok], cols[ok, k]
        out[:, k] = np.interp(tn, tk, xk, left=np.nan, right=np.nan)
        j = np.clip(np.searchsorted(tk, tn), 1, tk.size - 1)
        exact = np.minimum(np.abs(tn - tk[j - 1]), np.abs(tn - tk[j])) <= 1e-9
        wide = (tk[j] - tk[j - 1]) > max_gap_s
        out[wide & ~exact, k] = np.nan
    return out.reshape((tn.size,) + arr.shape[1:])


def uniform_grid(t_s: np.ndarray, x: np.ndarray, dt_s: float | None = None,
                 max_gap_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(t_grid, x_grid)``: the record on a regular grid from its first time, step ``dt_s``.

    Parameters
    ----------
    t_s : ndarray (N,)
        Sample times, s, increasing.
    x : ndarray (N,) or (N, K)
        Values, NaN where not measured.
    dt_s : float, optional
        Grid step; the record's median step by default.
    max_gap_s : float, optional
        Longest gap bridged (module docstring); :func:`default_max_gap_s` of the record's
        own median step by default (not of the grid's: a grid finer than the record must
        not turn every interval into a gap).
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    own = median_step_s(t)
    step = own if dt_s is None else float(dt_s)
    if not (np.isfinite(step) and step > 0):
        raise AnalysisError(f"the grid step must be > 0 s, got {dt_s!r}")
    n = int(np.floor((t[-1] - t[0]) / step + 1e-6)) + 1
    grid = t[0] + step * np.arange(n)
    gap = default_max_gap_s(own) if max_gap_s is None else float(max_gap_s)
    return grid, interpolate_at(t, x, grid, gap)


def finite_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop), ...]``: the maximal runs of True in a boolean array (stop exclusive)."""
    m = np.asarray(mask, dtype=bool).reshape(-1)
    if m.size == 0:
        return []
    edges = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist()))
