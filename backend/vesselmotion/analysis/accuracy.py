"""Errors of a measured motion series against a known truth, frame by frame.

Used by the accuracy benchmarks (truth = the synthetic scene's motions) and by tests. Both
series are matched on their frame index; only frames measured ("ok") in the measured series
and present in the truth count. Errors are reported in millimetres and degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..motion.series import DOFS, MotionSeries

__all__ = ["DofErrors", "errors_against_truth"]


@dataclass(frozen=True)
class DofErrors:
    """Per-DOF errors of a measured series.

    Attributes
    ----------
    rmse : dict of str -> float
        Root-mean-square error per DOF: mm for surge/sway/heave, degrees for roll/pitch/yaw.
    max_abs : dict of str -> float
        Largest absolute error per DOF (same units).
    n_compared : int
        Frames that were measured and have a truth.
    n_frames : int
        Frames of the measured series.
    n_bad : int
        Measured frames whose error exceeds ``bad_mm`` in any translation or ``bad_deg`` in
        any rotation: wrong measurements that were reported as good.
    """

    rmse: dict
    max_abs: dict
    n_compared: int
    n_frames: int
    n_bad: int


def errors_against_truth(measured: MotionSeries, truth: MotionSeries, bad_mm: float = 5.0,
                         bad_deg: float = 0.5) -> DofErrors:
    """Compare ``measured`` with ``truth`` frame by frame (see the module docstring)."""
    pos = {int(f): i for i, f in enumerate(truth.frame)}
    ok = measured.ok
    rows = [(i, pos[int(f)]) for i, f in enumerate(measured.frame) if ok[i] and int(f) in pos]
    scale = np.array([1000.0] * 3 + [1.0] * 3)
    if not rows:
        nan = {d: float("nan") for d in DOFS}
        return DofErrors(nan, dict(nan), 0, len(measured), 0)
    mi, ti = (np.array(x) for x in zip(*rows))
    err = (measured.motions[mi] - truth.motions[ti]) * scale
    # Angles: wrap the difference into (-180, 180].
    err[:, 3:] = (err[:, 3:] + 180.0) % 360.0 - 180.0
    rmse = {d: float(np.sqrt(np.nanmean(err[:, k] ** 2))) for k, d in enumerate(DOFS)}
    mx = {d: float(np.nanmax(np.abs(err[:, k]))) for k, d in enumerate(DOFS)}
    bad = (np.abs(err[:, :3]) > bad_mm).any(axis=1) | (np.abs(err[:, 3:]) > bad_deg).any(axis=1)
    return DofErrors(rmse, mx, len(rows), len(measured), int(bad.sum()))
