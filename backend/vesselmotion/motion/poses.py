"""From camera poses to the six motions (../shared/formats.md, "From poses to motions").

With ``T_c_v(t)`` the camera-from-vessel pose at time t and ``t0`` the reference instant,
the vessel's pose in earth axes is::

    T_e_v(t) = inv(T_c_v(t0)) @ T_c_v(t)

Earth axes are the vessel axes at the reference instant. The translation of ``T_e_v`` is
(surge, sway, heave) in metres; its rotation gives (roll, pitch, yaw) by
:func:`~vesselmotion.motion.rotations.rpy_from_matrix` (ZYX), in degrees. The camera's own
pose never needs to be known: it cancels in the product.

Lever arms: the pose solvers are given the target points **in vessel axes about the CoG**
(vessel.json), so the pose they return is already ``T_cam_from_vessel`` and its
translation is the CoG's; no lever-arm correction is needed. For a target whose points
are given in its own frame, convert its pose first with
:func:`T_cam_from_vessel_from_target_pose`.

A missing frame is a pose full of NaN; it gives a NaN row of motions and is never
interpolated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotations import matrix_from_rpy, mean_rotation, rpy_from_matrix
from .transforms import invert_transform

__all__ = [
    "Reference",
    "reference_pose",
    "motions_from_poses",
    "poses_from_motions",
    "measured_mask",
    "T_cam_from_vessel_from_target_pose",
]

_KINDS = ("first", "time", "mean")


@dataclass(frozen=True)
class Reference:
    """Which instant defines the earth axes (the zero of every motion).

    Attributes
    ----------
    kind : {"first", "time", "mean"}
        "first": the first measured frame. "time": the measured frame nearest ``t_s``.
        "mean": the mean pose over the measured frames in ``[t_s, t_s + window_s]``.
    t_s : float or None
        Time in seconds (required by "time" and "mean").
    window_s : float or None
        Window length in seconds, >= 0 (required by "mean").
    """

    kind: str = "first"
    t_s: float | None = None
    window_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"reference kind must be one of {_KINDS}, got {self.kind!r}")
        if self.kind in ("time", "mean") and (self.t_s is None or not np.isfinite(self.t_s)):
            raise ValueError(f"reference kind {self.kind!r} needs a finite t_s (seconds), got {self.t_s!r}")
        if self.kind == "mean" and (self.window_s is None or not np.isfinite(self.window_s)
                                    or self.window_s < 0):
            raise ValueError(f"reference kind 'mean' needs window_s >= 0 (seconds), got {self.window_s!r}")


def _check_poses(T) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"poses must have shape (N, 4, 4), got {T.shape}")
    return T


def measured_mask(T) -> np.ndarray:
    """Boolean mask (N,) of frames whose pose (N, 4, 4) is fully finite."""
    T = _check_poses(T)
    return np.all(np.isfinite(T.reshape(T.shape[0], 16)), axis=1)


def reference_pose(T, t_s, ref: Reference) -> np.ndarray:
    """The reference pose ``T_c_v(t0)`` (4, 4).

    Parameters
    ----------
    T : array-like, shape (N, 4, 4)
        ``T_cam_from_vessel`` per frame, NaN where the frame was not measured.
    t_s : array-like, shape (N,) or None
        Frame times in seconds (needed by "time" and "mean"; ignored by "first").
    ref : Reference

    Raises
    ------
    ValueError
        When no measured frame qualifies (the message says which and what to change).
    """
    T = _check_poses(T)
    ok = measured_mask(T)
    if ref.kind == "first":
        if not ok.any():
            raise ValueError("no measured frame: cannot take the first one as the reference")
        return T[int(np.argmax(ok))].copy()
    if t_s is None:
        raise ValueError(f"reference kind {ref.kind!r} needs the frame times t_s")
    t = np.asarray(t_s, dtype=float).reshape(-1)
    if t.shape[0] != T.shape[0]:
        raise ValueError(f"t_s must have {T.shape[0]} values (one per pose), got {t.shape[0]}")
    ok &= np.isfinite(t)
    if ref.kind == "time":
        if not ok.any():
            raise ValueError(f"no measured frame to take as the reference near t = {ref.t_s} s")
        dist = np.where(ok, np.abs(t - ref.t_s), np.inf)
        return T[int(np.argmin(dist))].copy()
    t_end = ref.t_s + ref.window_s
    sel = ok & (t >= ref.t_s) & (t <= t_end)
    if not sel.any():
        raise ValueError(f"no measured frame in the reference window [{ref.t_s}, {t_end}] s; "
                         "widen the window or move it to where the target was tracked")
    out = np.eye(4)
    out[:3, :3] = mean_rotation(T[sel, :3, :3])
    out[:3, 3] = T[sel, :3, 3].mean(axis=0)
    return out


def motions_from_poses(T_cam_from_vessel, reference: Reference | np.ndarray = Reference(),
                       t_s=None) -> np.ndarray:
    """Six motions per frame from camera-from-vessel poses.

    Parameters
    ----------
    T_cam_from_vessel : array-like, shape (N, 4, 4)
        Pose per frame (metres), NaN for frames without a measurement.
    reference : Reference or array-like (4, 4)
        How to choose the reference pose, or the reference pose ``T_c_v(t0)`` itself
        (e.g. fixed at the start of a live stream).
    t_s : array-like (N,), optional
        Frame times in seconds; needed by the "time" and "mean" references.

    Returns
    -------
    motions : ndarray, shape (N, 6)
        surge, sway, heave [m] and roll, pitch, yaw [deg] in earth axes; NaN rows for
        missing frames. ``N = 0`` gives an empty (0, 6) array.
    """
    T = _check_poses(T_cam_from_vessel)
    out = np.full((T.shape[0], 6), np.nan)
    if T.shape[0] == 0:
        return out
    if isinstance(reference, Reference):
        T_ref = reference_pose(T, t_s, reference)
    else:
        T_ref = np.asarray(reference, dtype=float)
        if T_ref.shape != (4, 4) or not np.all(np.isfinite(T_ref)):
            raise ValueError(f"a reference pose must be a finite (4, 4) array, got shape {T_ref.shape}")
    ok = measured_mask(T)
    T_e_v = invert_transform(T_ref)[None] @ T[ok]
    out[ok, :3] = T_e_v[:, :3, 3]
    out[ok, 3:] = np.degrees(rpy_from_matrix(T_e_v[:, :3, :3]))
    return out


def T_cam_from_vessel_from_target_pose(T_cam_from_target, T_vessel_from_target) -> np.ndarray:
    """Camera-from-vessel pose of a target whose points are given in its own frame.

    ``T_c_v = T_c_t @ inv(T_v_t)``.

    Parameters
    ----------
    T_cam_from_target : array-like, shape (4, 4) or (N, 4, 4)
        Pose(s) from a solver fed with target-frame points (NaN rows stay NaN).
    T_vessel_from_target : array-like, shape (4, 4)
        Where the target sits on the vessel: maps target-frame points into vessel axes
        (about the CoG), metres.

    Returns
    -------
    ndarray, shape like ``T_cam_from_target``
    """
    T_ct = np.asarray(T_cam_from_target, dtype=float)
    T_vt = np.asarray(T_vessel_from_target, dtype=float)
    if T_ct.shape[-2:] != (4, 4) or T_ct.ndim not in (2, 3):
        raise ValueError(f"T_cam_from_target must have shape (4, 4) or (N, 4, 4), got {T_ct.shape}")
    if T_vt.shape != (4, 4):
        raise ValueError(f"T_vessel_from_target must have shape (4, 4), got {T_vt.shape}")
    return T_ct @ invert_transform(T_vt)


def poses_from_motions(motions) -> np.ndarray:
    """The inverse of :func:`motions_from_poses`' last step: poses (N, 4, 4) in the
    reference's (earth) axes from motions (N, 6) — surge, sway, heave in m, roll, pitch,
    yaw in deg (ZYX, :func:`~vesselmotion.motion.rotations.matrix_from_rpy`)."""
    m = np.asarray(motions, dtype=float).reshape(-1, 6)
    T = np.zeros((m.shape[0], 4, 4))
    T[:, :3, :3] = matrix_from_rpy(np.radians(m[:, 3:]))
    T[:, :3, 3] = m[:, :3]
    T[:, 3, 3] = 1.0
    return T
