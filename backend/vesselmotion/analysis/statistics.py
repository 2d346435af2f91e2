"""Motion statistics of a record or window: the ONE implementation the project uses.

Alarms (``vesselmotion.criteria``), the API's statistics and the spectra all call these
functions; nothing else defines them.

Definitions, for the finite samples ``x_i`` of a record (NaN = not measured, ignored):

- **peak_to_peak** = ``max(x) - min(x)``. PIANC (1995) quotes most motion criteria this way.
- **zero_to_peak** = ``max |x_i - mean(x)|``: the largest excursion from the record's mean
  line, as wave and ship-motion analysis measures amplitudes ("zero" = the mean level).
  PIANC (1995) quotes sway this way. The mean, not the value 0, is the zero because our
  earth axes are the pose at an arbitrary reference instant (the first frame): the same
  oscillation must give the same figure whenever the reference was taken. For a pure
  sine of amplitude A both definitions give A.
- **m0** (zeroth spectral moment) = ``mean((x_i - mean(x))**2)``, the variance (ddof = 0).
  By Parseval's theorem it equals the area under the one-sided variance spectrum of the
  mean-removed record, so a spectrum's m0 and this one agree.
- **significant_amplitude** = ``2 * sqrt(m0)``: half the significant height
  ``H_m0 = 4 sqrt(m0)`` of the record (PIANC 2012 quotes container criteria this way).
  For a sine of amplitude A, m0 = A**2 / 2, so the significant amplitude is sqrt(2)·A.

Every function takes an array and an ``axis`` (default: the last), so a stack of windows
(shape ``(n_windows, n_samples)``) is reduced in one call. Where a record has no finite
sample (or no sample at all) the result is NaN, never 0, and no warning is emitted.
Units are those of the input (m or deg).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np

__all__ = ["peak_to_peak", "zero_to_peak", "spectral_moment_m0", "significant_amplitude",
           "significant_amplitude_from_m0", "STATISTICS", "STATISTIC_NAMES", "statistic", "rms"]


def _finite(x: np.ndarray | list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(values, finite mask, count of finite along axis)`` with the axis kept last."""
    arr = np.asarray(x, dtype=float)
    mask = np.isfinite(arr)
    return arr, mask, np.count_nonzero(mask, axis=-1)


def _moved(x: np.ndarray | list[float], axis: int) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        raise ValueError(f"a statistic needs an array of samples, got the scalar {arr!r}")
    return np.moveaxis(arr, axis, -1)


def _nan_where_empty(value: np.ndarray, count: np.ndarray) -> np.ndarray | float:
    out = np.where(count > 0, value, np.nan)
    return float(out) if out.ndim == 0 else out


def _max_min(arr: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    hi = np.max(np.where(mask, arr, -np.inf), axis=-1, initial=-np.inf)
    lo = np.min(np.where(mask, arr, np.inf), axis=-1, initial=np.inf)
    return hi, lo


def _mean(arr: np.ndarray, mask: np.ndarray, count: np.ndarray) -> np.ndarray:
    total = np.sum(np.where(mask, arr, 0.0), axis=-1)
    return total / np.maximum(count, 1)


def peak_to_peak(x: np.ndarray | list[float], axis: int = -1) -> np.ndarray | float:
    """``max - min`` of the finite samples along ``axis`` (NaN when there are none).

    Parameters
    ----------
    x : array_like (..., n)
        Samples, e.g. heave in metres; NaN marks an unmeasured sample.
    axis : int
        Axis of the samples.

    Returns
    -------
    float or ndarray
        Same unit as ``x``; the reduced shape when ``x`` has more than one axis.
    """
    arr, mask, count = _finite(_moved(x, axis))
    hi, lo = _max_min(arr, mask)
    with np.errstate(invalid="ignore"):
        return _nan_where_empty(hi - lo, count)


def zero_to_peak(x: np.ndarray | list[float], axis: int = -1) -> np.ndarray | float:
    """Largest absolute deviation of the finite samples from their mean (module docstring)."""
    arr, mask, count = _finite(_moved(x, axis))
    hi, lo = _max_min(arr, mask)
    mean = _mean(arr, mask, count)
    with np.errstate(invalid="ignore"):
        return _nan_where_empty(np.maximum(hi - mean, mean - lo), count)


def spectral_moment_m0(x: np.ndarray | list[float], axis: int = -1) -> np.ndarray | float:
    """Zeroth spectral moment m0 = variance (ddof 0) of the finite samples (unit²)."""
    arr, mask, count = _finite(_moved(x, axis))
    mean = _mean(arr, mask, count)
    dev = np.where(mask, arr - mean[..., None], 0.0)
    return _nan_where_empty(np.sum(dev * dev, axis=-1) / np.maximum(count, 1), count)


def significant_amplitude_from_m0(m0: np.ndarray | float) -> np.ndarray | float:
    """``2 * sqrt(m0)``: the significant amplitude of a record (or spectrum) of moment m0."""
    out = 2.0 * np.sqrt(np.asarray(m0, dtype=float))
    return float(out) if out.ndim == 0 else out


def significant_amplitude(x: np.ndarray | list[float], axis: int = -1) -> np.ndarray | float:
    """``2 * sqrt(m0)`` of the finite samples (see the module docstring); NaN when none."""
    return significant_amplitude_from_m0(spectral_moment_m0(x, axis))


def rms(x: np.ndarray | list[float], axis: int = -1) -> np.ndarray | float:
    """Root-mean-square deviation from the record's mean, ``sqrt(m0)`` (unit of ``x``); NaN when none.

    About the mean, not about 0, for the reason given for ``zero_to_peak``: the motions'
    zero is the pose at an arbitrary reference instant. For a sine of amplitude A: A/sqrt(2).
    """
    out = np.sqrt(np.asarray(spectral_moment_m0(x, axis), dtype=float))
    return float(out) if out.ndim == 0 else out


Statistic = Callable[..., "np.ndarray | float"]

STATISTICS: Mapping[str, Statistic] = MappingProxyType({
    "peak_to_peak": peak_to_peak,
    "zero_to_peak": zero_to_peak,
    "significant_amplitude": significant_amplitude,
})
"""The statistics a criterion may be expressed in, by the name used in files and the API."""

STATISTIC_NAMES: tuple[str, ...] = tuple(STATISTICS)


def statistic(name: str) -> Statistic:
    """The statistic function called ``name`` (one of :data:`STATISTIC_NAMES`).

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.
    """
    try:
        return STATISTICS[name]
    except KeyError:
        raise ValueError(f"unknown statistic {name!r}; use one of "
                         f"{', '.join(STATISTIC_NAMES)}") from None
