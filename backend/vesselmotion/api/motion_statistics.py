"""Statistics per window and spectra of a source's motions (behind ``routers/statistics.py``).

The figures are those of ``analysis.statistics`` (the one implementation) and
``analysis.spectra`` (the one Welch spectrum); this module reads the samples, cuts the
windows and shapes the answers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from fastapi import HTTPException
from sqlalchemy.orm import Session

from ..analysis import statistics as st
from ..analysis.errors import AnalysisError
from ..analysis.spectra import band_energy, band_statistics, peak_period_s, welch_spectrum
from ..db.models import Source
from ..db.repositories import sample_blocks as blocks
from ..motion.series import DOF_UNITS
from .motion_queries import Scaling, resolved_range, scaling_of

__all__ = ["Columns", "load_columns", "window_statistics", "spectra", "MAX_WINDOWS",
           "MAX_ROWS"]

#: Most windows one statistics request may cut.
MAX_WINDOWS = 10_000
#: Most rows a statistics or spectrum request reads (a week at 25 Hz is 15 M).
MAX_ROWS = 10_000_000


@dataclass(frozen=True)
class Columns:
    """Samples at the answer's scale: ``values`` (n, k) NaN where not measured."""

    t_s: np.ndarray
    values: np.ndarray
    dofs: tuple[str, ...]
    t0_s: float | None
    t1_s: float | None
    scaling: Scaling


def load_columns(session: Session, source: Source, vessel_scale: float, t_range: tuple,
                 dofs: tuple[str, ...], prototype: bool) -> Columns:
    """The samples of ``t_range`` = (t0_s, t1_s) (answer time base), scaled as asked."""
    scaling = scaling_of(session, source, vessel_scale, prototype)
    window = resolved_range(session, source.id, t_range[0], t_range[1], scaling)
    if window is None:
        return Columns(np.empty(0), np.empty((0, len(dofs))), dofs, t_range[0], t_range[1],
                       scaling)
    connection = session.connection()
    estimate = blocks.rows_estimate(connection, source.id, *window)
    if estimate > MAX_ROWS:
        raise HTTPException(422, f"the range holds up to {estimate} samples, more than "
                                 f"{MAX_ROWS}: narrow t0_s/t1_s")
    raw = blocks.raw_columns(connection, source.id, window[0], window[1], dofs)
    values = np.where(raw.valid[:, None], raw.values, np.nan)
    factors = np.array([scaling.value_factor(d) for d in dofs])
    return Columns(np.asarray(scaling.t_out(raw.t_s), dtype=float), values * factors, dofs,
                   float(scaling.t_out(window[0])), float(scaling.t_out(window[1])), scaling)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _windows(cols: Columns, window_s: float | None) -> np.ndarray:
    if cols.t0_s is None or cols.t1_s is None:
        return np.empty(0)
    if window_s is None:
        return np.array([cols.t0_s, cols.t1_s])
    n = math.ceil((cols.t1_s - cols.t0_s) / window_s - 1e-9)
    if n > MAX_WINDOWS:
        raise HTTPException(422, f"window_s={window_s:g} cuts the range into {n} windows, more "
                                 f"than {MAX_WINDOWS}: use longer windows or a shorter range")
    return cols.t0_s + window_s * np.arange(max(n, 1) + 1)


def _stacked(x: np.ndarray, starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Windows of ``x`` as rows of a NaN-padded matrix (n_windows, longest)."""
    out = np.full((counts.size, max(int(counts.max(initial=0)), 1)), np.nan)
    rows = np.repeat(np.arange(counts.size), counts)
    cols = np.arange(rows.size) - np.repeat(np.cumsum(counts) - counts, counts)
    out[rows, cols] = x[starts[0]:starts[0] + rows.size] if rows.size else []
    return out


def _dof_stats(m: np.ndarray) -> list[dict]:
    finite = np.isfinite(m)
    n = finite.sum(axis=1)
    safe = np.where(finite, m, 0.0)
    mean = np.where(n > 0, safe.sum(axis=1) / np.maximum(n, 1), np.nan)
    hi = np.where(n > 0, np.max(np.where(finite, m, -np.inf), axis=1), np.nan)
    lo = np.where(n > 0, np.min(np.where(finite, m, np.inf), axis=1), np.nan)
    figures = {"peak_to_peak": st.peak_to_peak(m), "zero_to_peak": st.zero_to_peak(m),
               "rms": st.rms(m), "significant_amplitude": st.significant_amplitude(m)}
    return [{"n_valid": int(n[k]), "mean": _num(mean[k]), "max": _num(hi[k]),
             "min": _num(lo[k]), **{name: _num(v[k]) for name, v in figures.items()}}
            for k in range(m.shape[0])]


def window_statistics(cols: Columns, window_s: float | None) -> list[dict]:
    """Consecutive windows ``[t0 + k w, t0 + (k+1) w)`` (one window: the whole range) and
    each motion's figures in each (WindowOut bodies)."""
    edges = _windows(cols, window_s)
    if edges.size < 2:
        return []
    index = np.searchsorted(cols.t_s, edges, side="left")
    starts, counts = index[:-1], np.diff(index)
    per_dof = {d: _dof_stats(_stacked(cols.values[:, j], starts, counts))
               for j, d in enumerate(cols.dofs)}
    return [{"t0_s": float(edges[k]), "t1_s": float(min(edges[k + 1], cols.t1_s)),
             "n_samples": int(counts[k]), "dofs": {d: per_dof[d][k] for d in cols.dofs}}
            for k in range(counts.size)]


def spectra(cols: Columns, segment_s: float | None) -> dict[str, dict]:
    """Welch spectrum of each motion (DofSpectrumOut bodies); 422 when one cannot be made."""
    # Bands and the default segment are defined at prototype scale: a model-scale answer
    # places them with the vessel's N, a prototype one with 1.
    scale = 1.0 if cols.scaling.prototype else cols.scaling.scale
    out = {}
    for j, dof in enumerate(cols.dofs):
        try:
            spectrum = welch_spectrum(cols.t_s, cols.values[:, j], segment_s, scale)
        except AnalysisError as err:
            raise HTTPException(422, f"{dof}: {err}") from None
        m0 = band_energy(spectrum)
        unit = DOF_UNITS[dof]
        out[dof] = {
            "unit": f"{unit}²/Hz", "f_hz": spectrum.f_hz.tolist(), "psd": spectrum.psd.tolist(),
            "df_hz": spectrum.df_hz, "dt_s": spectrum.dt_s,
            "segment_samples": spectrum.segment_samples, "n_segments": spectrum.n_segments,
            "m0": m0, "significant_amplitude": float(st.significant_amplitude_from_m0(m0)),
            "peak_period_s": _num(peak_period_s(spectrum)),
            "bands": [{**b.to_dict(), "peak_period_s": _num(b.peak_period_s)}
                      for b in band_statistics(spectrum, scale)]}
    return out
