"""Seeded tracking of a vessel's rigid targets, frame after frame.

Per frame: predict the vessel's pose from the motion so far; re-find every target point
near its predicted position with a local sub-pixel search (edge line fits for cuboid
corners, template KLT for ``points`` targets); solve all targets jointly as one rigid
body (weighted by each point's uncertainty); drop points whose reprojection error is far
above the rest and re-solve; then judge the result. A frame whose solve fails the checks
(too few points, reprojection RMS too high, an implausible jump) is reported ``lost`` with
no pose: a marked gap is better than a wrong measurement. Tracking recovers from the last
good pose with a wider search.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import PoseError, TrackingError
from ..motion.rotations import rotation_angle
from ..targets import Vessel
from .camera import CameraModel
from .edges import EdgeSearch
from .joint import refine_pose_weighted
from .pose import SolverConfig, solve_pose
from .model_refine import EdgeObs, refine_pose_on_edges
from .target_health import HealthConfig, HealthEvent, TargetHealthMonitor
from .target_measure import CuboidMeasurer, KltMeasurer, PointObs, measure_cuboid_edges

__all__ = ["TrackerConfig", "FrameMeasurement", "VesselTracker", "STATUS_TARGETS_DISAGREE", "STILL_CONTRAST_PX"]

STATUS_TARGETS_DISAGREE = "targets_disagree"
"""Status of a frame whose targets moved against each other (which one is not known yet)."""


@dataclass(frozen=True)
class TrackerConfig:
    """Tracking parameters.

    Attributes
    ----------
    solver : SolverConfig
        The pose solver whose pose is reported for each frame. Tracking itself always uses
        a least-squares pose (this solver when it refines, else SQPnP+LM); an unrefined
        solver's pose (POSIT, as in the study) is checked against it.
    search_radius_px : float
        Edge search half-width around the predicted edges in normal tracking.
    acquire_radius_px : float
        Edge search half-width when (re-)acquiring from a seed or after a loss.
    max_rms_px : float
        Frames whose reprojection RMS exceeds this are ``lost``.
    min_points : int
        Fewest points for a pose (a pose needs 4; more protects against a wrong one).
    max_step_m, max_step_deg : float
        Largest plausible change of the vessel's pose between consecutive frames.
    outlier_px : float
        Points whose residual exceeds ``max(outlier_px, 4 * median residual)`` are dropped.
    weighted : bool
        Combine points by their uncertainty after the solver (not applied to ``posit``,
        which reproduces the study as it was).
    resample_px : float
        When the solved pose moves the points by more than this from the prediction, the
        edges are measured a second time around the solved pose.
    model_refine : bool
        After the corner solve, refine the pose on the measured edge lines themselves
        (:mod:`~vesselmotion.vision.model_refine`: every visible model edge laid onto its
        image line, KLT points alongside). Needs ``weighted``. Always on for a vessel with
        a target that declares edges (``Target.line_edges``): their lines count only there.
    health : HealthConfig
        Target health: the targets compared with each other pair by pair, a target that
        moved on deck flagged and (by default) left out of the solve from then on
        (:mod:`~vesselmotion.vision.target_health`).
    still : bool
        Still-image measurement, for photographs or a model held still (the study's static
        tests). In a still scene the errors that set the result are those every frame
        repeats, which averaging frames cannot remove, so: the edge refinement on; every
        edge sampled further from its ends (STILL_TRIM_PX, and STILL_CORNER_CLEARANCE_PX at
        acute corners), where the edge meeting it there bends the points by a few
        thousandths of a pixel that change with the sub-pixel phase (``bench verification``
        on a plain floor, 400 frames per pose: the reference pose 0.124 -> 0.004 mm off,
        surge -10 mm 0.309 -> 0.145 mm); and, without a background plate
        (:class:`VesselTracker` ``background``), each edge line given a systematic
        uncertainty of STILL_CONTRAST_PX over its contrast (``refine_pose_on_edges``'
        ``contrast_px``), so that low-contrast silhouettes, which a textured background
        moves, count less. On video the sensor noise and compression differ from frame to
        frame, the points near the corners and the weak edges carry information the pose
        needs, and the default measures better (``bench accuracy``'s "still-image settings"
        row), so it is off.
    """

    solver: SolverConfig = field(default_factory=SolverConfig)
    search_radius_px: float = 4.0
    acquire_radius_px: float = 7.0
    max_rms_px: float = 1.0
    min_points: int = 6
    max_step_m: float = 0.05
    max_step_deg: float = 3.0
    outlier_px: float = 1.0
    weighted: bool = True
    resample_px: float = 0.6
    model_refine: bool = False
    health: HealthConfig = field(default_factory=HealthConfig)
    still: bool = False


#: TrackerConfig.still's edge search: samples kept this far (px) from every edge's ends, and
#: further from an acute corner (EdgeSearch.trim_px and corner_clearance_px; video: 2.5 and 3).
STILL_TRIM_PX = 4.0
STILL_CORNER_CLEARANCE_PX = 5.0
#: TrackerConfig.still's systematic line uncertainty: contrast_px of refine_pose_on_edges.
STILL_CONTRAST_PX = 1.0


@dataclass(frozen=True)
class FrameMeasurement:
    """One frame's result.

    Attributes
    ----------
    status : str
        "ok" or why there is no pose ("lost", "decode_error", ...).
    T_cam_from_vessel : ndarray (4, 4) or None
    rms_px : float
        Reprojection RMS of the points used (NaN without a pose).
    points : tuple of PointObs
        The points used by the pose (after outlier rejection).
    target_rms_px : dict of str -> float
        Reprojection RMS per target.
    target_states : dict of str -> str
        Each target's health (:meth:`TargetHealthMonitor.update`): ``learning``, ``ok``,
        ``loose``, ``disagree``, ``unmeasured`` or ``excluded``; empty for a frame without
        a pose.
    health_event : HealthEvent or None
        A target found out of place in this frame.
    """

    status: str
    T_cam_from_vessel: np.ndarray | None
    rms_px: float
    points: tuple[PointObs, ...] = ()
    target_rms_px: dict = field(default_factory=dict)
    target_states: dict = field(default_factory=dict)
    health_event: HealthEvent | None = None

    @property
    def n_points(self) -> int:
        return len(self.points)


def _T(R, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


class VesselTracker:
    """Stateful tracker of one vessel seen by one camera.

    Use :meth:`initialise` on the seed's frame, then :meth:`track` on each following frame
    (or :meth:`skip` for a frame that could not be decoded).

    ``background``, optional (H, W): a still scene's background plate, the scene without the
    targets as the camera sees it (greyscale, the camera's frame size;
    :func:`~vesselmotion.ingest.background.read_background`). The silhouettes' edge profiles
    are then corrected for the background's texture
    (:func:`~vesselmotion.vision.edges.measure_edges`). Only for a background that does not
    move: a floor, a drained basin, a wall; not water.
    """

    def __init__(self, camera: CameraModel, vessel: Vessel, config: TrackerConfig | None = None,
                 background: np.ndarray | None = None) -> None:
        self.camera = camera
        self.vessel = vessel
        self.config = config or TrackerConfig()
        # A still scene's background plate (the scene without the targets, greyscale, the
        # frames' size): the silhouettes' edge profiles are corrected for its texture.
        self.background = None
        if background is not None:
            bg = np.asarray(background, dtype=np.float32)
            if bg.ndim != 2 or not np.isfinite(bg).all():
                raise ValueError(f"the background plate must be a finite greyscale image, got shape {bg.shape}")
            if (bg.shape[1], bg.shape[0]) != tuple(camera.image_size_wh):
                raise ValueError(f"the background plate is {bg.shape[1]}x{bg.shape[0]} px but the camera's frames are "
                                 f"{camera.image_size_wh[0]}x{camera.image_size_wh[1]} px")
            self.background = bg
        # Targets with known faces (cuboids, meshed superstructures, ArUco markers' black
        # squares) are measured by their edges; points without a mesh are followed by KLT.
        edged = [t for t in vessel.targets
                 if t.kind in ("cuboid", "aruco") or (t.kind == "points" and (t.faces or t.line_edges))]
        self._cuboids = [CuboidMeasurer(t, camera) for t in edged]
        self._klt = [KltMeasurer(t, camera) for t in vessel.targets if t not in edged]
        # Tracking always runs on a least-squares pose (a prediction from an unrefined
        # solver such as POSIT drifts off the edges); the configured solver gives the
        # reported pose (see _report).
        solver = self.config.solver
        self._tracking_solver = solver if solver.refine else SolverConfig(method="sqpnp", refine=True)
        # Declared edges (a hull's sheer line) count through their lines: the model-based
        # refinement runs whenever a target declares them.
        self._refine = self.config.model_refine or self.config.still or any(t.line_edges for t in vessel.targets)
        # Still scenes trim more of each edge at its corners (STILL_TRIM_PX, STILL_CORNER_CLEARANCE_PX).
        self._search = (EdgeSearch(trim_px=STILL_TRIM_PX, corner_clearance_px=STILL_CORNER_CLEARANCE_PX)
                        if self.config.still else None)
        self._last: np.ndarray | None = None
        self._prev: np.ndarray | None = None
        self._lost_run = 0
        self.health = TargetHealthMonitor(self.config.health)

    # ------------------------------------------------------------------ public
    def initialise(self, image: np.ndarray, seed_targets: dict) -> FrameMeasurement:
        """Start from an operator's seed: ``{target: {point: (x_px, y_px)}}`` (raw pixels)."""
        obj, img = [], []
        for tname, pts in seed_targets.items():
            target = self.vessel.target(tname)
            for pname, xy in pts.items():
                if pname not in target.points_m:
                    raise TrackingError(f"seed names point {pname!r} that target {tname!r} does not have")
                obj.append(target.points_m[pname])
                img.append(np.asarray(xy, dtype=float))
        if len(obj) < 4:
            raise TrackingError(f"the seed gives {len(obj)} points; a pose needs at least 4 non-coplanar points")
        try:
            est = solve_pose(np.array(obj), np.array(img), self.camera, SolverConfig(method="sqpnp", refine=True))
        except PoseError as err:
            raise TrackingError(f"no pose from the seed points: {err}") from err
        T = _T(est.R, est.t)
        for m in self._cuboids:
            m.reset_polarity()
        self.health.reset()
        for radius in (self.config.acquire_radius_px, self.config.search_radius_px, 2.0):
            result = self._measure_and_solve(image, T, radius)
            if result.T_cam_from_vessel is None:
                raise TrackingError(f"could not find the seeded targets in the seed frame ({result.status}: "
                                    f"{result.n_points} points measured, a pose needs {self._fewest_points})")
            T = result.T_cam_from_vessel
        for k in self._klt:
            k.set_template(image, T, seed_targets.get(k.target.name, {}))
        if self._klt:
            result = self._measure_and_solve(image, T, 2.0)
        result = self._judge(result, T, T)
        if result.status != "ok":
            raise TrackingError(
                f"the seed frame could not be measured well enough (rms {result.rms_px:.2f} px, "
                f"{result.n_points} points): check the seed and the camera calibration"
            )
        self._last, self._prev, self._lost_run = result.T_cam_from_vessel, None, 0
        return self._report(self._watch(result))

    def track(self, image: np.ndarray) -> FrameMeasurement:
        """Measure the next frame."""
        if self._last is None:
            raise TrackingError("the tracker has not been initialised from a seed")
        pred = self._predict()
        radius = self.config.search_radius_px if self._lost_run == 0 else self.config.acquire_radius_px
        result = self._measure_and_solve(image, pred, radius)
        if result.T_cam_from_vessel is not None and self._shift_px(result, pred) > self.config.resample_px:
            # The edges were sampled where the prediction put them; when the pose moved
            # noticeably, sample again where they really are.
            result = self._measure_and_solve(image, result.T_cam_from_vessel, 2.0)
        result = self._judge(result, pred, self._last)
        if result.status == "ok":
            self._prev = self._last if self._lost_run == 0 else None
            self._last = result.T_cam_from_vessel
            self._lost_run = 0
            return self._report(self._watch(result))
        self._prev = None
        self._lost_run += 1
        return result

    def skip(self) -> None:
        """A frame without an image: the next prediction must not assume continuity."""
        self._prev = None
        self._lost_run += 1

    # ----------------------------------------------------------------- private
    def _predict(self) -> np.ndarray:
        if self._prev is None:
            return self._last
        # Constant velocity in the camera frame: T_next = T_last @ inv(T_prev) @ T_last.
        step = self._last @ np.linalg.inv(self._prev)
        return step @ self._last

    def _shift_px(self, result: FrameMeasurement, T_pred) -> float:
        """Largest image displacement of the measured points between T_pred and the result."""
        X = np.array([o.xyz_m for o in result.points])
        T = result.T_cam_from_vessel
        a = self.camera.project_pose(X, T_pred[:3, :3], T_pred[:3, 3])
        b = self.camera.project_pose(X, T[:3, :3], T[:3, 3])
        return float(np.max(np.linalg.norm(a - b, axis=1)))

    def _watch(self, result: FrameMeasurement) -> FrameMeasurement:
        """The targets' health judged on a good frame's tracking pose."""
        T = result.T_cam_from_vessel
        states, event = self.health.update(self.camera, T[:3, :3], T[:3, 3], result.points)
        if "disagree" in states.values() or (event is not None and event.state == "loose"):
            # Targets moved against each other and which one is not known, or the one that
            # moved is only now found (this frame's pose still used it): the pose is
            # suspect, a marked gap is better (tracking goes on from it all the same).
            return replace(result, status=STATUS_TARGETS_DISAGREE, T_cam_from_vessel=None,
                           target_states=states, health_event=event)
        # Tracking goes on from the solved pose; the reported one carries the hand-over
        # correction once a target is left out (TargetHealthMonitor.corrected).
        return replace(result, T_cam_from_vessel=self.health.corrected(T), target_states=states,
                       health_event=event)

    def _measure(self, image, T, radius) -> tuple[list[PointObs], list[EdgeObs]]:
        out = self.health.excluded
        cuboids = [m for m in self._cuboids if m.target.name not in out]
        obs, edges = measure_cuboid_edges(image, cuboids, T, radius, with_edges=self._refine,
                                          background=self.background, search=self._search)
        for k in self._klt:
            if k.target.name not in out:
                obs.extend(k.measure(image, T))
        return obs, edges

    @property
    def _fewest_points(self) -> int:
        """Fewest measured points a frame's pose is solved from (a pose needs 4 at least)."""
        return max(self.config.min_points, 4)

    def _measure_and_solve(self, image, T_pred, radius) -> FrameMeasurement:
        obs, edges = self._measure(image, T_pred, radius)
        if len(obs) < self._fewest_points:
            return FrameMeasurement("lost", None, float("nan"), tuple(obs))
        for _ in range(2):
            pose = self._solve(obs, T_pred)
            if pose is None:
                return FrameMeasurement("lost", None, float("nan"), tuple(obs))
            R, t, res = pose
            limit = max(self.config.outlier_px, 4 * float(np.median(res)))
            keep = res <= limit
            if keep.all() or keep.sum() < self.config.min_points:
                break
            obs = [o for o, k in zip(obs, keep) if k]
        # The refinement polishes well-located edges: not in a wide acquisition search, whose
        # edges may still be neighbours caught by mistake (the corner solve's outlier test
        # throws those out; a pose laid on them would be pulled off).
        if self._refine and self.config.weighted and len(edges) >= 3 and radius <= self.config.search_radius_px:
            R, t, res = self._on_edges(edges, obs, R, t)
        T = _T(R, t)
        return FrameMeasurement("ok", T, float(np.sqrt(np.mean(res**2))), tuple(obs), _per_target_rms(obs, res))

    def _on_edges(self, edges: list[EdgeObs], obs: list[PointObs], R, t):
        """The corner solve's pose refined on the edge lines; residuals of ``obs`` under it."""
        edged = {m.target.name for m in self._cuboids}
        free = [o for o in obs if o.target not in edged]
        fit = refine_pose_on_edges(
            edges, self.camera, R, t, points_m=[o.xyz_m for o in free], points_px=[o.xy_px for o in free],
            points_sigma_px=[o.sigma_px for o in free],
            contrast_px=STILL_CONTRAST_PX if self.config.still and self.background is None else 0.0)
        X = np.array([o.xyz_m for o in obs])
        uv = np.array([o.xy_px for o in obs])
        res = np.linalg.norm(self.camera.project_pose(X, fit.R, fit.t) - uv, axis=1)
        return fit.R, fit.t, res

    def _solve(self, obs, T_pred):
        X = np.array([o.xyz_m for o in obs])
        uv = np.array([o.xy_px for o in obs])
        cfg = self._tracking_solver
        try:
            est = solve_pose(X, uv, self.camera, cfg, guess=(T_pred[:3, :3], T_pred[:3, 3]))
        except PoseError:
            return None
        R, t, res = est.R, est.t, np.asarray(est.residuals_px, dtype=float)
        if self.config.weighted:
            sig = np.array([o.sigma_px for o in obs])
            wp = refine_pose_weighted(X, uv, sig, self.camera, R, t)
            R, t, res = wp.R, wp.t, wp.residuals_px
        return R, t, res

    def _report(self, tracked: FrameMeasurement) -> FrameMeasurement:
        """The frame's reported pose: the configured solver on the tracked points.

        Without refinement (``posit``, the study's method) the configured solver differs from
        the tracking one; its pose is reported, unless it is further from the least-squares
        pose than a frame's plausible motion (a POSIT failure): then the frame is
        ``solver_failed``, a gap rather than a wrong measurement.
        """
        solver = self.config.solver
        if solver == self._tracking_solver or tracked.T_cam_from_vessel is None:
            return tracked
        X = np.array([o.xyz_m for o in tracked.points])
        uv = np.array([o.xy_px for o in tracked.points])
        try:
            est = solve_pose(X, uv, self.camera, solver)
        except PoseError:
            return replace(tracked, status="solver_failed", T_cam_from_vessel=None, rms_px=float("nan"))
        T = _T(est.R, est.t)
        T_ls = tracked.T_cam_from_vessel
        far_m = float(np.linalg.norm(T[:3, 3] - T_ls[:3, 3])) > self.config.max_step_m
        far_deg = float(np.degrees(rotation_angle(T[:3, :3], T_ls[:3, :3]))) > self.config.max_step_deg
        res = np.asarray(est.residuals_px, dtype=float)
        if far_m or far_deg:
            return replace(tracked, status="solver_failed", T_cam_from_vessel=None, rms_px=est.rms_px,
                           target_rms_px=_per_target_rms(tracked.points, res))
        return replace(tracked, T_cam_from_vessel=T, rms_px=est.rms_px, target_rms_px=_per_target_rms(tracked.points, res))

    def _judge(self, result: FrameMeasurement, T_pred, T_last) -> FrameMeasurement:
        if result.T_cam_from_vessel is None:
            return result
        cfg = self.config
        reason = None
        if result.n_points < cfg.min_points:
            reason = "lost"
        elif not result.rms_px <= cfg.max_rms_px:
            reason = "lost"
        else:
            T = result.T_cam_from_vessel
            step_m = float(np.linalg.norm(T[:3, 3] - T_last[:3, 3]))
            step_deg = float(np.degrees(rotation_angle(T_last[:3, :3], T[:3, :3])))
            # After lost frames the vessel may have moved further, but never unboundedly:
            # a pose far from the last good one is a wrong one.
            budget = min(1 + self._lost_run, 4)
            if step_m > cfg.max_step_m * budget or step_deg > cfg.max_step_deg * budget:
                reason = "lost"
        if reason is None:
            return result
        return FrameMeasurement(reason, None, result.rms_px, result.points, result.target_rms_px)


def _per_target_rms(obs, res) -> dict:
    out: dict[str, list[float]] = {}
    for o, r in zip(obs, res):
        out.setdefault(o.target, []).append(float(r))
    return {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in out.items()}
