"""Froude scaling of a 1:N physical model to its prototype.

With equal Froude numbers ``V / sqrt(g L)`` (same gravity, geometric scale N): lengths
scale by N, times by sqrt(N), velocities by sqrt(N), accelerations by 1, angles by 1.
"""

from __future__ import annotations

import math

import numpy as np

from .series import MotionSeries

__all__ = ["length_factor", "time_factor", "velocity_factor", "to_prototype"]


def _checked(scale: float) -> float:
    n = float(scale)
    if not (math.isfinite(n) and n > 0):
        raise ValueError(f"scale must be a finite number > 0 (N of a 1:N model), got {scale!r}")
    return n


def length_factor(scale: float) -> float:
    """Prototype length / model length = N."""
    return _checked(scale)


def time_factor(scale: float) -> float:
    """Prototype time / model time = sqrt(N)."""
    return math.sqrt(_checked(scale))


def velocity_factor(scale: float) -> float:
    """Prototype velocity / model velocity = sqrt(N)."""
    return math.sqrt(_checked(scale))


def to_prototype(series: MotionSeries, scale: float, t_origin_s: float = 0.0) -> MotionSeries:
    """Model-scale motions to prototype scale.

    Parameters
    ----------
    series : MotionSeries
        Motions at model scale (metres, degrees, seconds).
    scale : float
        N of the 1:N model.
    t_origin_s : float
        Time that stays fixed: ``t_p = t_origin + (t - t_origin) * sqrt(N)``. The default 0
        suits files, whose times run from the start of the recording; pass the first
        time for wall-clock-stamped series.

    Returns
    -------
    MotionSeries
        surge, sway, heave x N; t about ``t_origin_s`` x sqrt(N); angles, frames, rms_px,
        n_points and status unchanged; ``meta["scale"] = "prototype (1:N Froude)"``.

    Raises
    ------
    ValueError
        For an invalid scale, or a series already marked as prototype.
    """
    n = length_factor(scale)
    if str(series.meta.get("scale", "")).startswith("prototype"):
        raise ValueError(f"series is already at prototype scale ({series.meta['scale']}); not scaling twice")
    motions = np.array(series.motions, dtype=float)
    motions[:, :3] *= n
    t = t_origin_s + (series.t_s - t_origin_s) * time_factor(n)
    meta = dict(series.meta)
    meta["scale"] = f"prototype (1:{n:g} Froude)"
    return MotionSeries(t_s=t, frame=series.frame, motions=motions, rms_px=series.rms_px,
                        n_points=series.n_points, status=series.status, meta=meta)
