"""Welch variance spectra of motions, and their split into long-wave and wind-wave bands.

This is the ONE spectrum implementation: the CLI, the API's ``/sources/{id}/spectrum`` and
``/statistics``, the comparison's transfer functions and the summaries all call
:func:`welch_spectrum` / :func:`welch_cross_spectrum` and :func:`band_energy`.

Definitions
-----------
- The record is put on a regular grid at its median step (:mod:`.sampling`: gaps of up
  to 2.5 steps bridged linearly, longer gaps split it into runs). Each run at least one
  segment long is cut into Hann-windowed segments of ``segment_s`` with 50 % overlap, the
  mean of each segment removed (``detrend="constant"``); the one-sided periodograms are
  averaged over all segments of all runs (Welch 1967; ``scipy.signal.welch``).
- The spectrum is a **variance density** S(f) in unit²/Hz (m²/Hz or deg²/Hz), one-sided,
  so that the **band energy** ``m0[f_lo, f_hi) = sum of S(f_k) * df`` over the bins with
  ``f_lo <= f_k < f_hi`` and, over all bins, m0 ≈ the variance of the record (Parseval,
  Hann window normalised to unit power). The spectral significant amplitude is then
  ``2 * sqrt(m0)`` (:func:`~vesselmotion.analysis.statistics.significant_amplitude_from_m0`).
- **Bands** (:func:`band_limits_hz`), periods T given at **prototype** scale and divided
  by ``sqrt(N)`` for a 1:N model (Froude: times scale by sqrt(N)):
  ``long_wave``: 30 s <= T < 300 s (infragravity waves, moored-ship resonance);
  ``wind_wave``: T < 30 s up to the Nyquist frequency (wind sea and swell);
  ``very_low``: T >= 300 s including the zero-frequency bin (slow drift, tide, offsets).
  The three add up to the total m0.
- Default segment (:func:`default_segment_s`): 600 s prototype (twice the longest
  long-wave period, so the band's lower edge is resolved with df = 1/600 Hz), shortened to
  a quarter of the longest run when the record is shorter than four segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from .errors import AnalysisError
from .sampling import finite_runs, median_step_s, uniform_grid
from .statistics import significant_amplitude_from_m0

__all__ = ["Spectrum", "CrossSpectrum", "LONG_WAVE_PERIODS_S", "BAND_NAMES", "default_segment_s",
           "welch_spectrum", "welch_cross_spectrum", "band_energy", "band_limits_hz", "BandStats",
           "band_statistics", "peak_period_s"]

#: Long-wave band, prototype periods (s): 30 <= T < 300.
LONG_WAVE_PERIODS_S = (30.0, 300.0)
BAND_NAMES = ("very_low", "long_wave", "wind_wave")
_MIN_SEGMENT = 8


@dataclass(frozen=True)
class Spectrum:
    """A one-sided variance density spectrum.

    Attributes
    ----------
    f_hz : ndarray (F,)
        Frequencies from 0 to Nyquist, step ``df_hz``.
    psd : ndarray (F,)
        Variance density, unit²/Hz.
    dt_s : float
        Sampling interval of the grid.
    segment_samples : int
        Samples per Welch segment.
    n_segments : int
        Segments averaged (all runs).
    """

    f_hz: np.ndarray
    psd: np.ndarray
    dt_s: float
    segment_samples: int
    n_segments: int

    @property
    def df_hz(self) -> float:
        return 1.0 / (self.segment_samples * self.dt_s)


@dataclass(frozen=True)
class CrossSpectrum:
    """Auto- and cross-spectral densities of an input x and an output y (same grid).

    ``pxy`` is the one-sided cross-spectral density of ``scipy.signal.csd(x, y)``: for
    ``y(t) = g x(t - tau)``, ``pxy = g pxx exp(-2 pi i f tau)``.
    """

    f_hz: np.ndarray
    pxx: np.ndarray
    pyy: np.ndarray
    pxy: np.ndarray
    dt_s: float
    segment_samples: int
    n_segments: int

    @property
    def df_hz(self) -> float:
        return 1.0 / (self.segment_samples * self.dt_s)


def _time_factor(scale: float) -> float:
    """sqrt(N): prototype time / model time (Froude)."""
    try:
        n = float(scale)
    except (TypeError, ValueError):
        n = math.nan
    if not (math.isfinite(n) and n > 0):
        raise AnalysisError(f"scale must be a number > 0 (N of a 1:N model, 1 at full size), got {scale!r}")
    return math.sqrt(n)


def default_segment_s(scale: float = 1.0) -> float:
    """600 s prototype at the record's scale: ``600 / sqrt(N)`` s for a 1:N model."""
    return 2.0 * LONG_WAVE_PERIODS_S[1] / _time_factor(scale)


def _runs_and_segment(t_s, x, segment_s: float | None, scale: float) -> tuple[list[np.ndarray], float, int]:
    """Finite runs of the gridded columns, the grid step and the segment length (samples)."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    arr = np.asarray(x, dtype=float)
    if arr.shape[0] != t.size:
        raise AnalysisError(f"values must have one row per time: {t.size} times, {arr.shape[0]} rows")
    dt = median_step_s(t)
    _, grid = uniform_grid(t, arr.reshape(t.size, -1), dt)
    runs = [grid[a:b] for a, b in finite_runs(np.all(np.isfinite(grid), axis=1))]
    longest = max((len(r) for r in runs), default=0)
    if longest < _MIN_SEGMENT:
        raise AnalysisError(f"a spectrum needs a run of at least {_MIN_SEGMENT} measured samples without a "
                            f"long gap; the longest here has {longest}")
    if segment_s is None:
        nper = min(round(default_segment_s(scale) / dt), longest // 4)
    else:
        if not (math.isfinite(float(segment_s)) and segment_s > 0):
            raise AnalysisError(f"segment_s must be > 0 s, got {segment_s!r}")
        nper = min(round(float(segment_s) / dt), longest)
    nper = int(min(longest, max(_MIN_SEGMENT, nper)))
    return [r for r in runs if len(r) >= nper], dt, nper


def _n_segments(n: int, nper: int) -> int:
    step = nper - nper // 2
    return 1 + (n - nper) // step


def welch_spectrum(t_s, x, segment_s: float | None = None, scale: float = 1.0) -> Spectrum:
    """Welch variance density spectrum of one motion (module docstring).

    Parameters
    ----------
    t_s : array_like (N,)
        Sample times, s, increasing.
    x : array_like (N,)
        Values (m or deg), NaN where not measured.
    segment_s : float, optional
        Welch segment length, s (at most the longest run without a long gap). Omitted:
        :func:`default_segment_s` at ``scale``, at most a quarter of the longest run (so
        that at least 7 half-overlapping segments are averaged and, Hann windows at 50 %
        overlap summing to a constant, every sample weighs about the same in m0).
    scale : float
        N of a 1:N model (1 at full or prototype scale), for the default segment.

    Raises
    ------
    AnalysisError
        When no run of at least 8 measured samples exists.
    """
    runs, dt, nper = _runs_and_segment(t_s, x, segment_s, scale)
    total, count = None, 0
    for run in runs:
        f, p = signal.welch(run[:, 0], fs=1.0 / dt, window="hann", nperseg=nper, noverlap=nper // 2,
                            detrend="constant", scaling="density")
        k = _n_segments(len(run), nper)
        total = p * k if total is None else total + p * k
        count += k
    return Spectrum(f, total / count, dt, nper, count)


def welch_cross_spectrum(t_s, x, y, segment_s: float | None = None, scale: float = 1.0) -> CrossSpectrum:
    """Auto- and cross-spectra of input ``x`` and output ``y`` sampled at the same times.

    Same gridding, windows and averaging as :func:`welch_spectrum`; only the samples where
    both are measured are used.
    """
    xy = np.column_stack([np.asarray(x, dtype=float).reshape(-1), np.asarray(y, dtype=float).reshape(-1)])
    runs, dt, nper = _runs_and_segment(t_s, xy, segment_s, scale)
    acc = {"xx": 0.0, "yy": 0.0, "xy": 0.0}
    count = 0
    kw = dict(fs=1.0 / dt, window="hann", nperseg=nper, noverlap=nper // 2, detrend="constant",
              scaling="density")
    f = None
    for run in runs:
        k = _n_segments(len(run), nper)
        f, pxx = signal.welch(run[:, 0], **kw)
        _, pyy = signal.welch(run[:, 1], **kw)
        _, pxy = signal.csd(run[:, 0], run[:, 1], **kw)
        acc["xx"] = acc["xx"] + k * pxx
        acc["yy"] = acc["yy"] + k * pyy
        acc["xy"] = acc["xy"] + k * pxy
        count += k
    return CrossSpectrum(f, acc["xx"] / count, acc["yy"] / count, acc["xy"] / count, dt, nper, count)


def band_energy(spectrum: Spectrum, f_lo_hz: float = 0.0, f_hi_hz: float = math.inf) -> float:
    """m0 of the band ``f_lo <= f < f_hi``: ``sum(psd) * df`` over its bins (unit²).

    With the defaults, the total m0 of the spectrum (≈ the record's variance).
    """
    sel = (spectrum.f_hz >= f_lo_hz) & (spectrum.f_hz < f_hi_hz)
    return float(np.sum(spectrum.psd[sel]) * spectrum.df_hz)


def band_limits_hz(scale: float = 1.0) -> dict[str, tuple[float, float]]:
    """``{band: (f_lo_hz, f_hi_hz)}`` of :data:`BAND_NAMES` at the record's scale (module docstring)."""
    root = _time_factor(scale)
    t_short, t_long = (p / root for p in LONG_WAVE_PERIODS_S)
    return {"very_low": (0.0, 1.0 / t_long), "long_wave": (1.0 / t_long, 1.0 / t_short),
            "wind_wave": (1.0 / t_short, math.inf)}


def peak_period_s(spectrum: Spectrum, f_lo_hz: float = 0.0, f_hi_hz: float = math.inf) -> float:
    """Period of the highest spectral bin in the band (zero-frequency bin excluded), s; NaN if none."""
    sel = (spectrum.f_hz >= f_lo_hz) & (spectrum.f_hz < f_hi_hz) & (spectrum.f_hz > 0)
    if not np.any(sel) or not np.any(spectrum.psd[sel] > 0):
        return math.nan
    f = spectrum.f_hz[sel]
    return float(1.0 / f[int(np.argmax(spectrum.psd[sel]))])


@dataclass(frozen=True)
class BandStats:
    """One band of a spectrum: limits (Hz), m0 (unit²), 2·sqrt(m0) and the peak period (s)."""

    name: str
    f_lo_hz: float
    f_hi_hz: float
    m0: float
    significant_amplitude: float
    peak_period_s: float

    def to_dict(self) -> dict:
        return {"name": self.name, "f_lo_hz": self.f_lo_hz,
                "f_hi_hz": None if math.isinf(self.f_hi_hz) else self.f_hi_hz, "m0": self.m0,
                "significant_amplitude": self.significant_amplitude, "peak_period_s": self.peak_period_s}


def band_statistics(spectrum: Spectrum, scale: float = 1.0) -> list[BandStats]:
    """The three bands of :func:`band_limits_hz` for this spectrum, in :data:`BAND_NAMES` order."""
    out = []
    for name, (lo, hi) in band_limits_hz(scale).items():
        m0 = band_energy(spectrum, lo, hi)
        out.append(BandStats(name, lo, hi, m0, float(significant_amplitude_from_m0(m0)),
                             peak_period_s(spectrum, lo, hi)))
    return out
