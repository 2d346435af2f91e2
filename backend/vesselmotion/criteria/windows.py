"""Statistics over a sliding (trailing) time window, with gaps.

At time ``t_now`` (the newest sample) the window holds the samples with
``t_now - window_s < t <= t_now``. A window yields a value only when its finite samples
cover at least ``min_coverage`` of its length: ``n_finite * sample_period_s >=
min_coverage * window_s``. Otherwise it yields **no value** (None, or NaN in arrays), never a
zero: a short or gappy window would understate the motions. ``sample_period_s`` is the
median spacing of the samples in the window unless the caller knows it (a lost frame that
is not pushed at all then still counts as missing).

The statistics themselves are ``vesselmotion.analysis.statistics`` (the one definition).
Times are seconds on one clock; the caller converts model times to prototype first.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.statistics import statistic as statistic_function
from .errors import CriteriaError

__all__ = ["SlidingWindow", "windowed_statistic", "TIME_TOLERANCE_S"]

TIME_TOLERANCE_S = 1e-6
"""Slack on time comparisons (window edges, hold times, timeouts), seconds. It absorbs the
float noise of converted times (``0.1 * k * sqrt(100)`` is not exactly ``k``) and of Unix
timestamps (a float64 near 1.7e9 s resolves about 2e-7 s), and is far below any frame
interval, so a sample exactly ``window_s`` old is reliably outside the window."""


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise CriteriaError(f"{name} must be a finite number of seconds > 0, got {value!r}")
    return value


class SlidingWindow:
    """The trailing window of ``n_channels`` sample streams that share their times.

    Parameters
    ----------
    window_s : float
        Length of the window, seconds (> 0).
    n_channels : int
        Values per sample (6 for the six motions).
    min_coverage : float
        Fraction of the window (0 < f <= 1) the finite samples must cover for a value.
    sample_period_s : float or None
        Nominal spacing of the samples; None = the median spacing inside the window.
    """

    def __init__(self, window_s: float, n_channels: int = 1, min_coverage: float = 0.8,
                 sample_period_s: float | None = None) -> None:
        self.window_s = _positive("window_s", window_s)
        if not 0.0 < float(min_coverage) <= 1.0:
            raise CriteriaError(f"min_coverage must be in (0, 1], got {min_coverage!r}")
        self.min_coverage = float(min_coverage)
        self.sample_period_s = (None if sample_period_s is None
                                else _positive("sample_period_s", sample_period_s))
        # Channels are rows so that each channel's window is one contiguous slice.
        self._t = np.empty(64)
        self._x = np.empty((int(n_channels), 64))
        self._n_finite = np.zeros(int(n_channels), dtype=np.int64)
        self._start = 0
        self._end = 0
        self._period: float | None = None

    @property
    def t_now(self) -> float | None:
        """Time of the newest sample (None before the first)."""
        return float(self._t[self._end - 1]) if self._end else None

    def __len__(self) -> int:
        return self._end - self._start

    def _make_room(self) -> None:
        n = self._end - self._start
        if self._start:
            self._t[:n] = self._t[self._start:self._end]
            self._x[:, :n] = self._x[:, self._start:self._end]
            self._start, self._end = 0, n
        if n == self._t.shape[0]:
            self._t = np.concatenate([self._t, np.empty_like(self._t)])
            self._x = np.concatenate([self._x, np.empty_like(self._x)], axis=1)

    def push(self, t_s: float, values: np.ndarray | list[float] | float) -> None:
        """Add a sample (NaN values = not measured) and drop those that left the window.

        Raises
        ------
        CriteriaError
            When ``t_s`` is not finite or not later than the previous sample, or
            ``values`` has the wrong length.
        """
        t = float(t_s)
        row = np.asarray(values, dtype=float).reshape(-1)
        if row.shape[0] != self._x.shape[0]:
            raise CriteriaError(f"a sample needs {self._x.shape[0]} values, got {row.shape[0]}")
        last = self.t_now
        if not math.isfinite(t) or (last is not None and t <= last):
            raise CriteriaError(f"sample times must be finite and increasing; got {t!r} after "
                                f"{last!r}: feed samples in time order")
        if self._end == self._t.shape[0]:
            self._make_room()
        self._t[self._end] = t
        self._x[:, self._end] = row
        self._end += 1
        self._n_finite += np.isfinite(row)
        edge = t - self.window_s + TIME_TOLERANCE_S
        gone = int(np.searchsorted(self._t[self._start:self._end], edge, side="right"))
        if gone:
            dropped = self._x[:, self._start:self._start + gone]
            self._n_finite -= np.count_nonzero(np.isfinite(dropped), axis=1)
            self._start += gone
        self._period = None

    def _sample_period(self) -> float | None:
        if self.sample_period_s is not None:
            return self.sample_period_s
        if self._period is None and len(self) >= 2:
            self._period = float(np.median(np.diff(self._t[self._start:self._end])))
        return self._period

    def coverage(self, channel: int = 0) -> float:
        """Fraction of the window covered by finite samples of ``channel`` (0 when unknown)."""
        period = self._sample_period()
        if period is None:
            return 0.0
        return int(self._n_finite[channel]) * period / self.window_s

    def statistic(self, name: str, channel: int = 0) -> float | None:
        """The statistic ``name`` of ``channel`` over the window, or None (too little data).

        Parameters
        ----------
        name : str
            One of ``vesselmotion.analysis.statistics.STATISTIC_NAMES``.
        channel : int
            Which value of the samples.
        """
        return self.reduce(statistic_function(name), channel)

    def reduce(self, function, channel: int = 0) -> float | None:  # noqa: ANN001 - a callable
        """``function(samples)`` of ``channel``'s window (NaN = not measured), or None when
        the window has too little data (the coverage rule of :meth:`statistic`)."""
        if self.coverage(channel) < self.min_coverage * (1.0 - 1e-9):  # 0.8 * 10 may round up
            return None
        value = float(function(self._x[channel, self._start:self._end]))
        return value if math.isfinite(value) else None


def windowed_statistic(t_s: np.ndarray, x: np.ndarray, window_s: float, name: str,
                       min_coverage: float = 0.8) -> np.ndarray:
    """The statistic ``name`` over the trailing window ending at every sample.

    Parameters
    ----------
    t_s : ndarray (N,)
        Increasing sample times, seconds.
    x : ndarray (N,)
        Samples (m or deg); NaN = not measured.
    window_s : float
        Window length, seconds, on the clock of ``t_s``.
    name : str
        The statistic (``peak_to_peak``, ``zero_to_peak``, ``significant_amplitude``).
    min_coverage : float
        See :class:`SlidingWindow`.

    Returns
    -------
    ndarray (N,)
        The value at each sample time; NaN where the window has too little data.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    values = np.asarray(x, dtype=float).reshape(-1)
    if t.shape != values.shape:
        raise CriteriaError(f"t_s and x must have the same length, got {t.shape[0]} "
                            f"and {values.shape[0]}")
    statistic_function(name)
    window = SlidingWindow(window_s, 1, min_coverage)
    out = np.full(t.shape[0], np.nan)
    for i, (ti, xi) in enumerate(zip(t, values)):
        window.push(ti, xi)
        value = window.statistic(name)
        if value is not None:
            out[i] = value
    return out
