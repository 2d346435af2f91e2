"""The six-motion time series: the in-memory form of the motions file.

Columns and units (../shared/formats.md): t [s], frame [-], surge, sway, heave [m],
roll, pitch, yaw [deg], rms_px [px], n_points [-], status [-]. A frame without a
measurement has NaN motions here (empty fields in the file) and a status other than "ok".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["DOFS", "TRANSLATION_DOFS", "ROTATION_DOFS", "DOF_UNITS", "MotionSeries"]

TRANSLATION_DOFS = ("surge", "sway", "heave")
ROTATION_DOFS = ("roll", "pitch", "yaw")
DOFS = TRANSLATION_DOFS + ROTATION_DOFS
DOF_UNITS = {"surge": "m", "sway": "m", "heave": "m", "roll": "deg", "pitch": "deg", "yaw": "deg"}


@dataclass(frozen=True)
class MotionSeries:
    """Six motions per frame.

    Attributes
    ----------
    t_s : ndarray (N,)
        Time of each frame, seconds.
    frame : ndarray (N,) of int
        Frame index in the source.
    motions : ndarray (N, 6)
        surge, sway, heave [m], roll, pitch, yaw [deg]; NaN rows where status != "ok".
    rms_px : ndarray (N,)
        Reprojection RMS of the pose, pixels (NaN when not measured).
    n_points : ndarray (N,) of int
        Image points used by the pose (0 when not measured).
    status : tuple of str, length N
        "ok" or the reason the frame has no measurement.
    meta : dict
        Metadata carried to JSON output and header comments (e.g. {"scale": "model"}).
    """

    t_s: np.ndarray
    frame: np.ndarray
    motions: np.ndarray
    rms_px: np.ndarray
    n_points: np.ndarray
    status: tuple[str, ...]
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float).reshape(-1)
        n = t.shape[0]
        frame = np.asarray(self.frame, dtype=np.int64).reshape(-1)
        motions = np.asarray(self.motions, dtype=float).reshape(-1, 6) if n else np.empty((0, 6))
        rms = np.asarray(self.rms_px, dtype=float).reshape(-1)
        npts = np.asarray(self.n_points, dtype=np.int64).reshape(-1)
        status = tuple(str(s) for s in self.status)
        for name, arr_len in (("frame", frame.shape[0]), ("motions", motions.shape[0]),
                              ("rms_px", rms.shape[0]), ("n_points", npts.shape[0]),
                              ("status", len(status))):
            if arr_len != n:
                raise ValueError(f"{name} must have {n} rows (as t_s), got {arr_len}")
        for arr in (t, frame, motions, rms, npts):
            arr.setflags(write=False)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "frame", frame)
        object.__setattr__(self, "motions", motions)
        object.__setattr__(self, "rms_px", rms)
        object.__setattr__(self, "n_points", npts)
        object.__setattr__(self, "status", status)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask (N,) of measured frames."""
        return np.array([s == "ok" for s in self.status], dtype=bool)

    def dof(self, name: str) -> np.ndarray:
        """One motion column (N,) by name ("surge" ... "yaw")."""
        return self.motions[:, DOFS.index(name)]
