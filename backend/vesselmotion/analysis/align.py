"""Time alignment of two records of the same motion: a lag and a linear clock drift.

Model: an event at time ``tau`` on the reference's clock happened at
``t = tau + lag_s + drift * (tau - t0_s)`` on the measured clock (``t0_s`` = the
reference's first time). ``lag_s`` is therefore what to add to the reference's times at
its start; ``drift`` (dimensionless, s per s; ``drift_ppm = 1e6 * drift``) is how fast its
clock runs slow relative to ours.

Estimation (:func:`fit_clock`):

1. Both records are put on one regular grid step, the coarser of their median steps
   (:mod:`.sampling`: the coarser record keeps its own samples and only the finer one is
   interpolated, which loses little; interpolating the coarser one would bias the
   sub-sample lag by an amount that varies with the drift), each DOF they share is
   standardised (mean removed, divided by its standard deviation; unmeasured samples then
   count as 0), and the cross-correlations of all shared DOFs are summed.
2. **Lag**: the highest peak of that sum among the lags at which the records overlap by
   at least half the shorter one (and within ``±max_lag_s`` when given), refined to a fraction of a sample by fitting a parabola through the peak and
   its two neighbours.
3. **Drift** (when the record allows): the reference is cut into ``n_windows`` windows;
   each window's lag is found the same way within a narrow search around the global lag
   (±max(10 steps, 1 % of the record)),
   and a straight line ``lag(tau) = lag_s + drift (tau - t0)`` is fitted to the windows whose
   correlation is at least 0.5 (weighted by it; one pass rejects windows more than four
   median deviations off). With fewer than 3 usable windows, or a slope within 3 of its
   standard errors of 0 (the windows' lags scatter more than they trend, as on a short
   record), the drift is 0 and the lag is that of the whole record.

The correlation must be positive: declare the reference's sign conventions (a reference
with one axis reversed correlates negatively on it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize, signal
from scipy.interpolate import make_interp_spline

from .errors import AnalysisError
from .sampling import default_max_gap_s, median_step_s, uniform_grid

__all__ = ["ClockFit", "AlignOptions", "fit_clock", "estimate_lag"]

_MIN_WINDOW_CORRELATION = 0.5
#: A fitted drift within this many standard errors of 0 is taken as 0.
_SIGNIFICANT = 3.0


@dataclass(frozen=True)
class ClockFit:
    """The reference clock against the measured one (module docstring).

    Attributes
    ----------
    lag_s : float
        Measured time minus reference time at ``t0_s``.
    drift : float
        Dimensionless rate (s/s).
    t0_s : float
        Reference time at which ``lag_s`` holds.
    correlation : float
        Pearson correlation of measured and reference at this clock (mean over DOFs).
    n_windows : int
        Windows the drift was fitted to (0: drift not estimated).
    """

    lag_s: float
    drift: float = 0.0
    t0_s: float = 0.0
    correlation: float = math.nan
    n_windows: int = 0

    @property
    def drift_ppm(self) -> float:
        return 1e6 * self.drift

    def measured_time(self, t_ref_s):
        """Reference times -> measured clock."""
        t = np.asarray(t_ref_s, dtype=float)
        return t + self.lag_s + self.drift * (t - self.t0_s)

    def reference_time(self, t_meas_s):
        """Measured times -> reference clock (inverse of :meth:`measured_time`)."""
        t = np.asarray(t_meas_s, dtype=float)
        return self.t0_s + (t - self.t0_s - self.lag_s) / (1.0 + self.drift)

    def to_dict(self) -> dict:
        return {"lag_s": self.lag_s, "drift_ppm": self.drift_ppm, "t0_s": self.t0_s,
                "correlation": None if math.isnan(self.correlation) else self.correlation,
                "n_windows": self.n_windows}


@dataclass(frozen=True)
class AlignOptions:
    """How to align (module docstring).

    ``lag_s`` given: no estimation at all; the clock is that lag and ``drift`` (0 if not
    given). ``drift`` given alone: only the lag is estimated. ``estimate_drift`` False:
    drift 0 unless given. ``max_lag_s``: search only lags within ±that (module docstring).
    """

    max_lag_s: float | None = None
    estimate_drift: bool = True
    n_windows: int = 8
    lag_s: float | None = None
    drift: float | None = None


@dataclass(frozen=True)
class _Grid:
    t0_s: float
    z: np.ndarray  # (n, k) standardised, 0 where unmeasured


def _standardised(t_s, x, dt_s: float) -> tuple[_Grid, np.ndarray]:
    """The record on the grid, standardised per column; and which columns vary at all."""
    t, grid = uniform_grid(t_s, x, dt_s)
    z = np.zeros_like(grid)
    usable = np.zeros(grid.shape[1], dtype=bool)
    for k in range(grid.shape[1]):
        col = grid[:, k]
        ok = np.isfinite(col)
        if np.count_nonzero(ok) < 4:
            continue
        sd = float(np.std(col[ok]))
        if sd > 0 and np.isfinite(sd):
            z[ok, k] = (col[ok] - col[ok].mean()) / sd
            usable[k] = True
    return _Grid(float(t[0]), z), usable


def _pearson_at(m: _Grid, r: _Grid, k: int, dt_s: float) -> float:
    """Pooled correlation of the overlapping parts at integer lag k (m[n + k] against r[n])."""
    a0, b0 = max(0, k), max(0, -k)
    n = min(m.z.shape[0] - a0, r.z.shape[0] - b0)
    if n < 2:
        return math.nan
    zm, zr = m.z[a0:a0 + n].ravel(), r.z[b0:b0 + n].ravel()
    den = math.sqrt(float(zm @ zm) * float(zr @ zr))
    return float(zm @ zr) / den if den > 0 else math.nan


def _peak(m: _Grid, r: _Grid, dt_s: float, lag_range_s: tuple[float, float],
          min_overlap: int) -> tuple[float, float]:
    """(lag_s refined, correlation) of the highest summed cross-correlation.

    Only lags within ``lag_range_s`` at which at least ``min_overlap`` samples overlap count.
    """
    n_m, n_r = m.z.shape[0], r.z.shape[0]
    c = sum(signal.correlate(m.z[:, k], r.z[:, k], mode="full", method="fft") for k in range(m.z.shape[1]))
    lags = signal.correlation_lags(n_m, n_r, mode="full")
    lag_s = m.t0_s - r.t0_s + lags * dt_s
    overlap = np.minimum(n_r, n_m - lags) - np.maximum(0, -lags)
    inside = np.flatnonzero((lag_s >= lag_range_s[0]) & (lag_s <= lag_range_s[1]) & (overlap >= min_overlap))
    if inside.size == 0:
        raise AnalysisError(f"the records do not overlap by {min_overlap * dt_s:g} s for any lag between "
                            f"{lag_range_s[0]:g} and {lag_range_s[1]:g} s; check that they are of the same test, "
                            "or give the lag")
    i = int(inside[np.argmax(c[inside])])
    delta = 0.0
    if inside[0] < i < inside[-1]:
        y0, y1, y2 = c[i - 1], c[i], c[i + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0:
            delta = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
    return float(lag_s[i] + delta * dt_s), _pearson_at(m, r, int(lags[i]), dt_s)


class _Spline:
    """A cubic spline through a record's measured samples; NaN off its span and across long gaps."""

    def __init__(self, t_s: np.ndarray, x: np.ndarray) -> None:
        ok = np.isfinite(x)
        self.knots = t_s[ok]
        self.spline = make_interp_spline(self.knots, x[ok], k=3)
        self.max_gap = default_max_gap_s(median_step_s(t_s))
        self.sd = float(np.std(x[ok]))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        out = self.spline(t)
        j = np.clip(np.searchsorted(self.knots, t), 1, self.knots.size - 1)
        out[(t < self.knots[0]) | (t > self.knots[-1]) | (self.knots[j] - self.knots[j - 1] > self.max_gap)] = np.nan
        return out


class _Refiner:
    """Sub-sample refinement on the records themselves (module docstring, step 2).

    Both records are cubic splines per DOF through their measured samples. For a lag
    ``L0 + e`` the measured record is evaluated at ``s + e/2`` and the reference at the
    reference times of ``s - e/2`` (``s``: the measured sample times of the window, fixed),
    and the summed cross-covariance of the DOFs, each divided by the records' own fixed
    standard deviations, is maximised over ``e``. Shifting both halves makes the sum
    exactly symmetric about the true lag whatever the window's edges, and a covariance
    (not Pearson's r) is not raised by the smoothing of noise that interpolating between
    noisy samples causes.
    """

    def __init__(self, t_meas, x_meas, t_ref, x_ref, columns: np.ndarray) -> None:
        self.t_m = np.asarray(t_meas, dtype=float)
        t_r = np.asarray(t_ref, dtype=float)
        x_m = np.asarray(x_meas, dtype=float).reshape(self.t_m.size, -1)[:, columns]
        x_r = np.asarray(x_ref, dtype=float).reshape(t_r.size, -1)[:, columns]
        self.meas = [_Spline(self.t_m, x_m[:, k]) for k in range(x_m.shape[1])]
        self.ref = [_Spline(t_r, x_r[:, k]) for k in range(x_r.shape[1])]

    def _selection(self, clock: ClockFit, window: tuple[float, float]) -> np.ndarray:
        tau = clock.reference_time(self.t_m)
        return (tau >= window[0]) & (tau <= window[1])

    def _pairs(self, clock: ClockFit, sel: np.ndarray, e: float):
        s = self.t_m[sel]
        tau = clock.reference_time(s - 0.5 * e)
        for ym, xr in zip(self.meas, self.ref):
            y, x = ym(s + 0.5 * e), xr(tau)
            ok = np.isfinite(x) & np.isfinite(y)
            if np.count_nonzero(ok) >= 4 and ym.sd * xr.sd > 0:
                yield ym.sd * xr.sd, x[ok] - x[ok].mean(), y[ok] - y[ok].mean()

    def covariance(self, clock: ClockFit, sel: np.ndarray, e: float) -> float:
        """Sum over DOFs of mean(dx dy) / (sd_x sd_y) at lag ``clock.lag_s + e``."""
        values = [float(dx @ dy) / (dx.size * sd) for sd, dx, dy in self._pairs(clock, sel, e)]
        return float(np.sum(values)) if values else math.nan

    def correlation(self, clock: ClockFit, window: tuple[float, float]) -> float:
        """Mean over DOFs of Pearson's r of measured against reference, for reference times in the window."""
        values = [float(dx @ dy) / math.sqrt(float(dx @ dx) * float(dy @ dy))
                  for _, dx, dy in self._pairs(clock, self._selection(clock, window), 0.0)
                  if float(dx @ dx) * float(dy @ dy) > 0]
        return float(np.mean(values)) if values else math.nan

    def refine(self, clock: ClockFit, window: tuple[float, float], step_s: float) -> tuple[float, float]:
        """(lag_s, correlation) maximising :meth:`covariance` within ``clock.lag_s ± step_s``."""
        sel = self._selection(clock, (window[0] + step_s, window[1] - step_s))

        def cost(e: float) -> float:
            c = self.covariance(clock, sel, e)
            return math.inf if math.isnan(c) else -c

        found = optimize.minimize_scalar(cost, bounds=(-step_s, step_s), method="bounded",
                                         options={"xatol": 1e-6 * step_s})
        e = float(found.x) if found.success and found.fun <= cost(0.0) else 0.0
        refined = replace(clock, lag_s=clock.lag_s + e)
        return refined.lag_s, self.correlation(refined, window)


def _common_grids(t_meas, x_meas, t_ref, x_ref) -> tuple[_Grid, _Grid, float]:
    dt_m, dt_r = median_step_s(t_meas), median_step_s(t_ref)
    dt = max(dt_m, dt_r)
    m, use_m = _standardised(t_meas, x_meas, dt)
    r, use_r = _standardised(t_ref, x_ref, dt)
    both = use_m & use_r
    if not np.any(both):
        raise AnalysisError("no motion common to both records varies: nothing to align on; give the lag")
    return _Grid(m.t0_s, m.z[:, both]), _Grid(r.t0_s, r.z[:, both]), dt, np.flatnonzero(both)


def _global_peak(m: _Grid, r: _Grid, dt: float, max_lag_s: float | None) -> tuple[float, float]:
    """The global lag: any lag overlapping half the shorter record, or within ``±max_lag_s``."""
    limit = math.inf if max_lag_s is None else float(max_lag_s)
    return _peak(m, r, dt, (-limit, limit), int(0.5 * min(m.z.shape[0], r.z.shape[0])))


def estimate_lag(t_meas, x_meas, t_ref, x_ref, max_lag_s: float | None = None) -> tuple[float, float]:
    """``(lag_s, correlation)`` of a reference against a measured record (module docstring, step 2).

    ``x_meas`` (N, K) and ``x_ref`` (M, K): the same K motions in the same columns, NaN where
    not measured. Without ``max_lag_s`` every lag at which the records overlap by at least
    half the shorter one is searched (so clocks with different origins are found).
    """
    m, r, dt, cols = _common_grids(t_meas, x_meas, t_ref, x_ref)
    lag, _ = _global_peak(m, r, dt, max_lag_s)
    refiner = _Refiner(t_meas, x_meas, t_ref, x_ref, cols)
    t_r = np.asarray(t_ref, dtype=float)
    return refiner.refine(ClockFit(lag, 0.0, float(t_r[0])), (float(t_r[0]), float(t_r[-1])), dt)


def _window_lags(m: _Grid, r: _Grid, dt: float, lag0: float, n_windows: int,
                 refiner: _Refiner) -> np.ndarray:
    """(n, 3) rows of (window centre on the reference clock, lag, correlation)."""
    n = r.z.shape[0]
    size = n // max(1, n_windows)
    search = max(10.0 * dt, 0.01 * n * dt)
    rows = []
    for w in range(n_windows):
        a = w * size
        sub = _Grid(r.t0_s + a * dt, r.z[a:a + size])
        if size < 16 or not np.any(sub.z):
            continue
        try:
            lag, _ = _peak(m, sub, dt, (lag0 - search, lag0 + search), int(0.8 * size))
        except AnalysisError:
            continue
        window = (sub.t0_s, sub.t0_s + (size - 1) * dt)
        lag, rho = refiner.refine(ClockFit(lag, 0.0, sub.t0_s), window, dt)
        rows.append((0.5 * (window[0] + window[1]), lag, rho))
    return np.array(rows, dtype=float).reshape(-1, 3)


def _line_fit(rows: np.ndarray, t0: float) -> tuple[float, float, float, int]:
    """Weighted line lag = a + b (tau - t0) with one pass of outlier rejection: (a, b, se_b, n)."""
    good = rows[np.nan_to_num(rows[:, 2]) >= _MIN_WINDOW_CORRELATION]
    for _ in range(2):
        if good.shape[0] < 3:
            return math.nan, math.nan, math.nan, 0
        x, y, w = good[:, 0] - t0, good[:, 1], good[:, 2]
        b, a = np.polyfit(x, y, 1, w=w)
        res = y - (a + b * x)
        mad = float(np.median(np.abs(res - np.median(res))))
        keep = np.abs(res) <= max(4.0 * 1.4826 * mad, 1e-9)
        if keep.all():
            break
        good = good[keep]
    wx = float(np.sum(w * w * (x - np.average(x, weights=w * w)) ** 2))
    se_b = math.sqrt(float(np.sum(w * w * res**2)) / max(1, x.size - 2) / wx) if wx > 0 else math.inf
    return float(a), float(b), se_b, int(good.shape[0])


def fit_clock(t_meas, x_meas, t_ref, x_ref, options: AlignOptions = AlignOptions()) -> ClockFit:
    """The clock of a reference record against a measured one (module docstring).

    Parameters
    ----------
    t_meas : array_like (N,)
        Measured times, s.
    x_meas : array_like (N, K)
        Measured motions (the K shared DOFs), NaN where not measured.
    t_ref : array_like (M,)
        Reference times, s, on its own clock.
    x_ref : array_like (M, K)
        The same K motions from the reference, NaN where not measured.
    options : AlignOptions

    Raises
    ------
    AnalysisError
        When nothing common varies or the records cannot overlap within ``max_lag_s``.
    """
    t_r = np.asarray(t_ref, dtype=float)
    t0, span = float(t_r[0]), (float(t_r[0]), float(t_r[-1]))
    if options.lag_s is not None:
        return ClockFit(float(options.lag_s), float(options.drift or 0.0), t0)
    m, r, dt, cols = _common_grids(t_meas, x_meas, t_ref, x_ref)
    lag0, _ = _global_peak(m, r, dt, options.max_lag_s)
    refiner = _Refiner(t_meas, x_meas, t_ref, x_ref, cols)
    if options.drift is not None or not options.estimate_drift:
        drift = float(options.drift or 0.0)
        # The grid lag is the lag at mid-record: referred to t0 through the given drift.
        guess = ClockFit(lag0 - drift * (0.5 * (span[0] + span[1]) - t0), drift, t0)
        lag, rho = refiner.refine(guess, span, dt)
        return ClockFit(lag, drift, t0, rho)
    a, b, se_b, used = _line_fit(_window_lags(m, r, dt, lag0, options.n_windows, refiner), t0)
    if used == 0 or abs(b) < _SIGNIFICANT * se_b:
        lag, rho = refiner.refine(ClockFit(lag0, 0.0, t0), span, dt)
        return ClockFit(lag, 0.0, t0, rho)
    clock = ClockFit(a, b, t0, 0.0, used)
    return replace(clock, correlation=refiner.correlation(clock, span))
