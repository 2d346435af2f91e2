"""Measuring a live stream frame by frame: acquire the targets, track them, give motions.

A stream has no frame numbers before it starts, so a seed.json given for a stream is used
on the first frame whatever its ``frame`` says (the operator clicked a recent snapshot;
a moored vessel stays within the acquisition radius of where it was). Without a seed the
cuboid targets are found unaided (:func:`~vesselmotion.vision.detect_cuboid.detect_vessel`
with the camera's viewing side).

(Re)acquisition: before the first success, and after ``reacquire_after_frames`` lost frames
in a row, the measurer tries where the points were last measured, then the seed, then
unaided detection (around the last pose when one is known), at most once every
``acquire_every_frames`` frames; the tracker keeps searching in between. After a
discontinuity (a reconnect) a failed first frame triggers an attempt at once. The earth axes never move: the reference pose is fixed at the first measured
frame of the stream's session (or given, when a restarted service resumes the session),
and ``on_reference`` is called once with it so that it can be stored.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import TrackingError
from ..motion.poses import motions_from_poses
from ..targets import Vessel
from ..vision.camera import CameraModel
from ..vision.detect_cuboid import DetectConfig, detect_vessel
from ..vision.tracker import STATUS_TARGETS_DISAGREE, FrameMeasurement, TrackerConfig, VesselTracker

log = logging.getLogger(__name__)

__all__ = ["LiveSetup", "LiveMeasurement", "LiveMeasurer", "LOST"]

LOST = "lost"


@dataclass(frozen=True)
class LiveSetup:
    """What a live measurer needs.

    Attributes
    ----------
    camera : CameraModel
        The calibration of this camera at this resolution.
    vessel : Vessel
    seed_targets : dict or None
        seed.json's ``targets`` ({target: {point: (x_px, y_px)}}), or None for unaided detection.
    detect : DetectConfig
        Unaided detection (``labelling.viewing_side`` resolves symmetric cubes).
    tracker : TrackerConfig
    reacquire_after_frames : int
        Lost frames in a row after which acquisition is tried again.
    acquire_every_frames : int
        Frames between two acquisition attempts (detection costs tens of milliseconds).
    """

    camera: CameraModel
    vessel: Vessel
    seed_targets: dict | None = None
    detect: DetectConfig = field(default_factory=DetectConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    reacquire_after_frames: int = 25
    acquire_every_frames: int = 12

    def __post_init__(self) -> None:
        if self.reacquire_after_frames < 1 or self.acquire_every_frames < 1:
            raise ValueError("reacquire_after_frames and acquire_every_frames must be >= 1")
        has_cuboid = any(t.kind == "cuboid" for t in self.vessel.targets)
        if self.seed_targets is None and not has_cuboid:
            raise TrackingError(f"vessel {self.vessel.name!r} has no cuboid target to find "
                                "unaided: give a seed for the stream")


@dataclass(frozen=True)
class LiveMeasurement:
    """One frame's result: status, motions (6,) in m and deg (None without a pose),
    reprojection RMS (px, NaN without a pose) and the number of points used."""

    status: str
    motions: np.ndarray | None
    rms_px: float
    n_points: int
    T_cam_from_vessel: np.ndarray | None = None


class LiveMeasurer:
    """Stateful measurer of one stream (see the module docstring).

    Parameters
    ----------
    setup : LiveSetup
    reference : ndarray (4, 4), optional
        ``T_cam_from_vessel`` of the session's reference frame, when resuming.
    on_reference : callable(ndarray (4, 4)), optional
        Called once when the reference is fixed here.
    """

    def __init__(self, setup: LiveSetup, reference: np.ndarray | None = None,
                 on_reference: Callable[[np.ndarray], None] | None = None) -> None:
        self.setup = setup
        self._tracker = VesselTracker(setup.camera, setup.vessel, setup.tracker)
        self._reference = None if reference is None else _checked_pose(reference)
        self._on_reference = on_reference
        self._tracking = False
        self._lost_run = 0
        self._since_attempt: int | None = None
        self._last_T: np.ndarray | None = None
        self._after_gap = False
        self._last_points: dict[str, dict[str, np.ndarray]] = {}

    @property
    def reference(self) -> np.ndarray | None:
        """The reference pose ``T_cam_from_vessel`` (4, 4), None before the first measurement."""
        return None if self._reference is None else self._reference.copy()

    def discontinuity(self) -> None:
        """Frames are missing before the next one (a reconnect, a drop): do not predict
        across them, and acquire again at once if tracking fails on the next frame."""
        if self._tracking:
            self._tracker.skip()
            self._after_gap = True

    def measure(self, image: np.ndarray) -> LiveMeasurement:
        """Measure one frame (H, W) uint8.

        Raises
        ------
        TrackingError
            The frames do not have the calibrated camera's size: no frame of this stream
            can be measured with this calibration.
        """
        self._check_size(image)
        if self._tracking and self._lost_run < self.setup.reacquire_after_frames:
            result = self._tracker.track(image)
            if result.status != "ok" and self._after_gap:
                # After a gap the vessel may be anywhere near: look for it at once.
                result = self._acquire(image) or result
            self._after_gap = False
            return self._outcome(result)
        result = self._acquire(image) if self._attempt_due() else None
        if result is None and self._tracking:
            # Between attempts the tracker keeps searching around the last good pose.
            result = self._tracker.track(image)
        return self._outcome(result)

    def _check_size(self, image: np.ndarray) -> None:
        h, w = image.shape[:2]
        if (w, h) != self.setup.camera.image_size_wh:
            cw, ch = self.setup.camera.image_size_wh
            raise TrackingError(f"the stream's frames are {w}x{h} but the camera was calibrated "
                                f"for {cw}x{ch}: give this camera's calibration at the stream's "
                                "resolution (or set the camera to that resolution)")

    def _attempt_due(self) -> bool:
        if self._since_attempt is None or self._since_attempt >= self.setup.acquire_every_frames:
            self._since_attempt = 0
            return True
        self._since_attempt += 1
        return False

    def _acquire(self, image: np.ndarray) -> FrameMeasurement | None:
        attempts = []
        if self._last_points:
            attempts.append(lambda: self._last_points)
        if self.setup.seed_targets is not None:
            attempts.append(lambda: self.setup.seed_targets)
        if any(t.kind == "cuboid" for t in self.setup.vessel.targets):
            attempts.append(lambda: detect_vessel(image, self.setup.camera, self.setup.vessel,
                                                  self.setup.detect,
                                                  predicted_T_cam_from_vessel=self._last_T).targets)
        for targets in attempts:
            try:
                result = self._tracker.initialise(image, targets())
            except TrackingError:
                continue
            self._tracking, self._since_attempt = True, None
            return result
        return None

    def _outcome(self, result: FrameMeasurement | None) -> LiveMeasurement:
        if result is not None and result.health_event is not None:
            log.warning("target health: %s", result.health_event.describe())
        if result is not None and result.status == STATUS_TARGETS_DISAGREE:
            # Tracked, but the targets disagree: no measurement, and no reason to search
            # the image again (a new acquisition would forget what target health learnt).
            self._lost_run = 0
            return LiveMeasurement(result.status, None, float(result.rms_px), 0)
        if result is None or result.status != "ok" or result.T_cam_from_vessel is None:
            self._lost_run += 1
            status = LOST if result is None else result.status
            rms = float("nan") if result is None else float(result.rms_px)
            return LiveMeasurement(status, None, rms, 0)
        self._lost_run = 0
        T = result.T_cam_from_vessel
        self._last_T = T
        self._last_points = {}
        for obs in result.points:
            self._last_points.setdefault(obs.target, {})[obs.name] = obs.xy_px
        if self._reference is None:
            self._reference = T.copy()
            if self._on_reference is not None:
                self._on_reference(T.copy())
        motions = motions_from_poses(T[None], self._reference)[0]
        return LiveMeasurement("ok", motions, float(result.rms_px), result.n_points, T)


def _checked_pose(T) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"a reference pose must be a finite (4, 4) array, got shape {T.shape}")
    return T.copy()
