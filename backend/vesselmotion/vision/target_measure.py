"""Re-finding one target's points near their predicted positions.

- :class:`CuboidMeasurer`: the visible edges of a cuboid are measured to sub-pixel
  (:mod:`.edges`) and each visible corner is the intersection of its edges' lines.
- :class:`KltMeasurer`: the points of a ``points`` (or marker) target are followed with
  pyramidal Lucas-Kanade against a template taken in the seed frame, started from their
  predicted positions. Matching against the seed frame rather than the previous frame keeps
  the points from drifting over a long recording.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..targets import Target
from .camera import CameraModel
from .cuboid import ViewPlanner
from .edges import EdgeSearch, intersect_line_sets, measure_edges
from .model_refine import EdgeObs

__all__ = ["PointObs", "CuboidMeasurer", "KltMeasurer", "measure_cuboids", "measure_cuboid_edges"]

#: Floor on a corner's standard deviation: below it the line-fit statistics are optimistic
#: (compression makes the errors along an edge correlated). On the H.264 benchmark clips the
#: corners' real frame-to-frame scatter is 0.05-0.1 px at 1080p.
MIN_CORNER_SIGMA_PX = 0.05


@dataclass(frozen=True)
class PointObs:
    """One measured target point.

    Attributes
    ----------
    target, name : str
        Which point of which target.
    xyz_m : ndarray (3,)
        The point in vessel axes, metres.
    xy_px : ndarray (2,)
        Where it was measured, raw pixels.
    sigma_px : float
        Its standard deviation, pixels.
    """

    target: str
    name: str
    xyz_m: np.ndarray
    xy_px: np.ndarray
    sigma_px: float


def _pose_parts(T):
    T = np.asarray(T, dtype=float)
    return T[:3, :3], T[:3, 3]


class CuboidMeasurer:
    """Sub-pixel corners of one polyhedral target (a cuboid, or a ``points`` target with mesh
    faces) from its visible edges."""

    def __init__(self, target: Target, camera: CameraModel) -> None:
        self.target = target
        self.camera = camera
        self._planner = ViewPlanner(target)
        self._polarity: dict[tuple[str, str], float] = {}

    def reset_polarity(self) -> None:
        """Forget which way each edge's intensity steps (re-learned at the next measure)."""
        self._polarity.clear()

    def plan(self, T_cam_from_vessel):
        """The visible edges under a pose: (view, edge end points in camera axes (E, 2, 3),
        expected polarity (E,), end points of the edges crowding them (C, 2, 3))."""
        R, t = _pose_parts(T_cam_from_vessel)
        view = self._planner.view(R, t)
        pol = np.array([self._polarity.get(e, 0.0) for e in view.edges])
        return view, self._in_camera(view.edges, R, t), pol, self._in_camera(view.crowding, R, t)

    def _in_camera(self, pairs, R, t) -> np.ndarray:
        """End points (N, 2, 3) in camera axes of the point-name pairs ``pairs``."""
        P = self.target.points_m
        return np.array([[R @ P[a] + t, R @ P[b] + t] for a, b in pairs]).reshape(-1, 2, 3)

    def background_sides(self, T_cam_from_vessel, view) -> np.ndarray:
        """Per visible edge of ``view`` (E,): +1 or -1, the side of its sample normals
        (:func:`~vesselmotion.vision.edges.measure_edges` ``outside``) where the background
        lies beyond a silhouette; 0 where the target lies on both sides."""
        R, t = _pose_parts(T_cam_from_vessel)
        P = self.target.points_m
        out = np.zeros(len(view.edges))
        for k, ((a, b), face) in enumerate(zip(view.edges, self._planner.silhouette_faces(R, t, view.edges))):
            if face is None:
                continue
            ab = self.camera.project(np.array([R @ P[a] + t, R @ P[b] + t]))
            centre = self.camera.project((np.array([P[c] for c in face]) @ R.T + t).mean(axis=0)[None])[0]
            d = ab[1] - ab[0]
            normal = np.array([-d[1], d[0]])
            out[k] = -np.sign(normal @ (centre - ab.mean(axis=0)))
        return out

    def learn_polarity(self, view, lines) -> None:
        """Remember which way each measured edge's intensity steps (the first time it is seen)."""
        for e, ln in zip(view.edges, lines):
            if ln is not None and e not in self._polarity:
                self._polarity[e] = ln.polarity

    def measure(self, image: np.ndarray, T_cam_from_vessel, radius_px: float) -> list[PointObs]:
        """Corners (raw pixels) found near the pose ``T_cam_from_vessel``."""
        return measure_cuboids(image, [self], T_cam_from_vessel, radius_px)


def measure_cuboids(image: np.ndarray, measurers: list[CuboidMeasurer], T_cam_from_vessel,
                    radius_px: float) -> list[PointObs]:
    """Corners of several cuboids of one vessel, all edges measured in one batch."""
    return measure_cuboid_edges(image, measurers, T_cam_from_vessel, radius_px, with_edges=False)[0]


def measure_cuboid_edges(image: np.ndarray, measurers: list[CuboidMeasurer], T_cam_from_vessel,
                         radius_px: float, with_edges: bool = True, background=None,
                         search: EdgeSearch | None = None) -> tuple[list[PointObs], list[EdgeObs]]:
    """:func:`measure_cuboids`, and (``with_edges``) every measured edge line with its model
    edge (for :func:`~vesselmotion.vision.model_refine.refine_pose_on_edges`).
    ``background`` (H, W), optional: the scene without the targets (a still scene's
    background plate), which the silhouettes are corrected for
    (:func:`~vesselmotion.vision.edges.measure_edges`). ``search``, optional: how the edges
    are searched (:class:`~vesselmotion.vision.edges.EdgeSearch`; its radius is ``radius_px``)."""
    if not measurers:
        return [], []
    plans = [m.plan(T_cam_from_vessel) for m in measurers]
    ends = np.concatenate([p[1] for p in plans])
    if ends.shape[0] == 0:
        return [], []
    pol = np.concatenate([p[2] for p in plans])
    crowd = np.concatenate([p[3] for p in plans])
    search = EdgeSearch(radius_px=radius_px) if search is None else replace(search, radius_px=radius_px)
    outside = None
    if background is not None:
        outside = np.concatenate([m.background_sides(T_cam_from_vessel, p[0]) for m, p in zip(measurers, plans)])
    lines = measure_edges(image, measurers[0].camera, ends, search, pol, crowd, background, outside)
    out = _corners(measurers, [p[0] for p in plans], lines)
    edges: list[EdgeObs] = []
    i = 0
    for m, (view, e, _, _) in zip(measurers, plans):
        mine = lines[i:i + len(e)]
        P = m.target.points_m
        if with_edges:
            edges.extend(EdgeObs(m.target.name, np.array([P[a], P[b]]), ln.normal, ln.offset, ln.sigma_px,
                             ln.span_px, ln.strength)
                         for (a, b), ln in zip(view.edges, mine) if ln is not None)
        i += len(e)
    return out, edges


def _corners(measurers: list[CuboidMeasurer], views, lines) -> list[PointObs]:
    """Every visible corner of several targets, each the intersection of its measured edge
    lines (``lines``: all the targets' edges, in the order of ``views``' edges), in one
    batch; learns the edges' polarities. Target by target, corner by corner."""
    sets, owner, names = [], [], []
    first = 0
    for k, (m, view) in enumerate(zip(measurers, views)):
        m.learn_polarity(view, lines[first:first + len(view.edges)])
        for corner in view.corners:
            e = view.corner_edges[corner]
            sets.append([first + i for i in e] + [-1] * (3 - len(e)))
            owner.append(k)
            names.append(corner)
        first += len(view.edges)
    if not sets:
        return []
    nan = np.full(2, np.nan)
    normal = np.array([ln.normal if ln is not None else nan for ln in lines]).reshape(-1, 2)
    offset = np.array([ln.offset if ln is not None else np.nan for ln in lines])
    sigma = np.array([ln.sigma_px if ln is not None else np.nan for ln in lines])
    xy_und, sig, ok = intersect_line_sets(normal, offset, sigma, np.array(sets))
    if not ok.any():
        return []
    raw = _distort(measurers[0].camera, xy_und[ok])
    sig = np.maximum(sig[ok], MIN_CORNER_SIGMA_PX)
    out = []
    for j, i in enumerate(np.flatnonzero(ok)):
        target = measurers[owner[i]].target
        out.append(PointObs(target.name, names[i], target.points_m[names[i]], raw[j], float(sig[j])))
    return out


def _distort(camera: CameraModel, xy_und: np.ndarray) -> np.ndarray:
    """Undistorted pixels (N, 2) back to raw pixels."""
    K = camera.camera_matrix
    xn = (xy_und - [K[0, 2], K[1, 2]]) / [K[0, 0], K[1, 1]]
    return camera.project(np.column_stack([xn, np.ones(len(xn))]))


@dataclass(frozen=True)
class KltConfig:
    """Lucas-Kanade settings: window (px), pyramid levels, accepted photometric error
    (mean absolute grey-level difference), and the sigma given to its points (px)."""

    window_px: int = 21
    levels: int = 2
    max_error: float = 25.0
    margin_px: int = 80
    sigma_px: float = 0.3


class KltMeasurer:
    """Template Lucas-Kanade tracking of a ``points`` target's seeded points."""

    def __init__(self, target: Target, camera: CameraModel, config: KltConfig | None = None) -> None:
        self.target = target
        self.camera = camera
        self.config = config or KltConfig()
        self._names: list[str] = []
        self._tmpl: np.ndarray | None = None
        self._box: tuple[int, int, int, int] | None = None
        self._p0: np.ndarray | None = None

    def set_template(self, image: np.ndarray, T_cam_from_vessel, seeded: dict) -> None:
        """Take the template from ``image``, at the points' projections under the pose.

        Only points named in ``seeded`` (those an operator saw) are tracked.
        """
        self._names = [n for n in self.target.point_names if n in seeded]
        if not self._names:
            self._tmpl = None
            return
        R, t = _pose_parts(T_cam_from_vessel)
        p0 = self.camera.project_pose(self.target.points_array(self._names), R, t)
        h, w = image.shape[:2]
        m = self.config.margin_px
        x0, y0 = (np.floor(p0.min(axis=0)) - m).astype(int)
        x1, y1 = (np.ceil(p0.max(axis=0)) + m).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        self._box = (x0, y0, x1, y1)
        self._tmpl = np.ascontiguousarray(image[y0:y1, x0:x1])
        self._p0 = (p0 - [x0, y0]).astype(np.float32)

    def measure(self, image: np.ndarray, T_cam_from_vessel) -> list[PointObs]:
        """Points found near their projections under ``T_cam_from_vessel``."""
        if self._tmpl is None:
            return []
        R, t = _pose_parts(T_cam_from_vessel)
        x0, y0, x1, y1 = self._box
        pred = self.camera.project_pose(self.target.points_array(self._names), R, t) - [x0, y0]
        cur = np.ascontiguousarray(image[y0:y1, x0:x1])
        c = self.config
        p1, status, err = cv2.calcOpticalFlowPyrLK(
            self._tmpl, cur, self._p0.reshape(-1, 1, 2), pred.astype(np.float32).reshape(-1, 1, 2),
            winSize=(c.window_px, c.window_px), maxLevel=c.levels,
            criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.005),
            flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
        )
        p1 = p1.reshape(-1, 2)
        ok = (status.reshape(-1) == 1) & (err.reshape(-1) < c.max_error)
        ok &= np.linalg.norm(p1 - pred, axis=1) < 0.5 * c.margin_px
        P = self.target.points_m
        return [
            PointObs(self.target.name, n, P[n], p1[i] + [x0, y0], c.sigma_px)
            for i, n in enumerate(self._names) if ok[i]
        ]
