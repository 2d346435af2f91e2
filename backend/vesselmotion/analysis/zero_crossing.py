"""Zero-up-crossing analysis of a motion record: individual waves, H1/3, and its amplitude.

Definitions (the time-domain counterpart of the spectral ``2 * sqrt(m0)``):

- **Zero line** = the mean of the record's finite samples, as for
  :func:`~vesselmotion.analysis.statistics.zero_to_peak` (earth axes are the pose at an
  arbitrary reference instant, so the value 0 has no meaning of its own).
- A **zero up-crossing** is where the mean-removed record goes from below zero to zero or
  above between two consecutive *finite* samples; its time is interpolated linearly.
- A **wave** is the stretch between two consecutive up-crossings; its **height** H is the
  highest minus the lowest sample in it, its **period** T the time between the crossings.
  A wave that contains an unmeasured (NaN) sample is not counted, nor are the partial
  waves before the first and after the last crossing.
- **H1/3** = the mean of the highest third of the wave heights: the ``round(n / 3)``
  largest of ``n`` waves (at least one). **H_max** = the largest height. **T_z** = the
  mean period.
- **Zero-crossing significant amplitude** = ``H1/3 / 2``.

How it relates to the spectral significant amplitude ``2 sqrt(m0)``: for a narrow-band
Gaussian record the heights are Rayleigh-distributed and H1/3 = 4.004 sqrt(m0)
(Longuet-Higgins 1952), so ``H1/3 / 2`` ≈ ``2 sqrt(m0)``: the two agree (within ~1 %, and a
few % on records of a few hundred waves). For a **pure sine** of amplitude A they do not:
every wave is 2A high, so ``H1/3 / 2 = A``, whereas m0 = A²/2 gives ``2 sqrt(m0) = sqrt(2) A``.
No noise threshold (hysteresis) is applied: noise riding on a flat record makes many small
waves, which lower H1/3 but not H_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ZeroCrossingStats", "zero_up_crossing_waves", "zero_crossing_statistics"]


@dataclass(frozen=True)
class ZeroCrossingStats:
    """Zero-up-crossing statistics of one record (module docstring); heights in the record's unit.

    Attributes
    ----------
    heights : ndarray (n,)
        Wave heights in time order.
    periods_s : ndarray (n,)
    h_third : float
        H1/3 (NaN without a complete wave).
    h_max : float
    t_z_s : float
        Mean zero-up-crossing period, s.
    """

    heights: np.ndarray
    periods_s: np.ndarray
    h_third: float
    h_max: float
    t_z_s: float

    @property
    def n_waves(self) -> int:
        return int(self.heights.size)

    @property
    def significant_amplitude(self) -> float:
        """``H1/3 / 2``."""
        return self.h_third / 2.0

    def to_dict(self) -> dict:
        return {"n_waves": self.n_waves, "h_third": _num(self.h_third), "h_max": _num(self.h_max),
                "t_z_s": _num(self.t_z_s), "significant_amplitude": _num(self.significant_amplitude)}


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def zero_up_crossing_waves(t_s, x) -> tuple[np.ndarray, np.ndarray]:
    """``(heights, periods_s)`` of the complete zero-up-crossing waves of a record (module docstring).

    Parameters
    ----------
    t_s : array_like (N,)
        Sample times, s, increasing.
    x : array_like (N,)
        Values (m or deg), NaN where not measured.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    v = np.asarray(x, dtype=float).reshape(-1)
    finite = np.isfinite(v)
    if np.count_nonzero(finite) < 3:
        return np.empty(0), np.empty(0)
    d = v - np.mean(v[finite])
    # Crossing between samples i and i+1 (both finite): d[i] < 0 <= d[i+1].
    with np.errstate(invalid="ignore"):
        up = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0) & finite[:-1] & finite[1:])
    if up.size < 2:
        return np.empty(0), np.empty(0)
    frac = -d[up] / (d[up + 1] - d[up])
    t_cross = t[up] + frac * (t[up + 1] - t[up])
    gaps = np.concatenate([[0], np.cumsum(~finite)])
    heights, periods = [], []
    for k in range(up.size - 1):
        a, b = up[k] + 1, up[k + 1] + 1  # the samples from after one crossing to the next crossing's end
        if gaps[b] - gaps[a] > 0:
            continue
        seg = d[a:b]
        heights.append(float(seg.max() - seg.min()))
        periods.append(float(t_cross[k + 1] - t_cross[k]))
    return np.array(heights), np.array(periods)


def zero_crossing_statistics(t_s, x) -> ZeroCrossingStats:
    """H1/3, H_max, T_z and the amplitude ``H1/3 / 2`` of a record (module docstring)."""
    heights, periods = zero_up_crossing_waves(t_s, x)
    if heights.size == 0:
        return ZeroCrossingStats(heights, periods, math.nan, math.nan, math.nan)
    top = max(1, int(round(heights.size / 3.0)))
    h_third = float(np.mean(np.sort(heights)[::-1][:top]))
    return ZeroCrossingStats(heights, periods, h_third, float(heights.max()), float(np.mean(periods)))
