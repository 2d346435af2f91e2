"""Known signals for the analysis tests: deterministic broadband motions and their records.

``broadband(t)`` is a sum of sines of fixed, incommensurate frequencies (0.05-0.9 Hz) and
phases: it has no period, so a cross-correlation has one clear peak, and it can be
evaluated at any time exactly, so a record shifted by a known lag or on a drifting clock
is sampled from the exact function (no interpolation in the truth).
"""

from __future__ import annotations

import numpy as np

from vesselmotion.formats.reference import ReferenceSeries
from vesselmotion.motion.series import MotionSeries

_RNG = np.random.default_rng(20240501)
_F_HZ = np.sort(_RNG.uniform(0.05, 0.9, 24))
_PHASE = _RNG.uniform(0, 2 * np.pi, 24)
_AMP = _RNG.uniform(0.5, 1.0, 24)


def broadband(t_s, seed: int = 0) -> np.ndarray:
    """A unit-scale broadband motion at times ``t_s`` (each ``seed`` another phase set)."""
    t = np.asarray(t_s, dtype=float)
    phase = _PHASE + seed * 1.7
    return (_AMP[:, None] * np.sin(2 * np.pi * _F_HZ[:, None] * t[None, :] + phase[:, None])).sum(0) / 4.0


def motions_of(t_s, columns: dict[str, np.ndarray], status=None, meta=None) -> MotionSeries:
    """A MotionSeries with the given DOF columns (others 0)."""
    from vesselmotion.motion.series import DOFS

    t = np.asarray(t_s, dtype=float)
    m = np.zeros((t.size, 6))
    for name, values in columns.items():
        m[:, DOFS.index(name)] = values
    status = tuple(status) if status is not None else ("ok",) * t.size
    m[np.array([s != "ok" for s in status])] = np.nan
    return MotionSeries(t, np.arange(t.size), m, np.full(t.size, 0.1), np.full(t.size, 12), status, meta or {})


def reference_of(t_s, columns: dict[str, np.ndarray], **kw) -> ReferenceSeries:
    """A ReferenceSeries with the given DOF columns (others NaN)."""
    from vesselmotion.motion.series import DOFS

    t = np.asarray(t_s, dtype=float)
    m = np.full((t.size, 6), np.nan)
    for name, values in columns.items():
        m[:, DOFS.index(name)] = values
    return ReferenceSeries(t, m, tuple(d for d in DOFS if d in columns), **kw)
