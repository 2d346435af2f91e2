"""Ground truth of the image: where every target point is and whether it can be seen.

The truth is computed exactly as the image is drawn: vessel-axis points mapped with
``T_cam_from_vessel = T_cam_from_earth @ T_earth_from_vessel`` and projected with the true
camera (``CameraModel.project``, lens distortion included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Body, Scene

__all__ = ["TruthPoints", "truth_points"]

_NEAR_M = 0.01


@dataclass(frozen=True)
class TruthPoints:
    """True image positions of every target point in one frame.

    Attributes
    ----------
    targets, points : tuple of str (P,)
        Target name and point name of each point, in vessel order.
    xy_px : ndarray (P, 2)
        ``CameraModel.project`` of the point in this frame's pose, raw pixels.
    visible : ndarray (P,) of bool
        On a front face of its body, not behind another body, in the image, and not under
        the water if its body is cut at the water line (or it is on no body).
    """

    targets: tuple[str, ...]
    points: tuple[str, ...]
    xy_px: np.ndarray
    visible: np.ndarray

    def visible_count(self, target: str | None = None) -> int:
        """Number of visible points (of one target, or of all)."""
        sel = np.ones(len(self.targets), bool) if target is None else np.array([t == target for t in self.targets])
        return int(np.count_nonzero(self.visible & sel))


def truth_points(scene: Scene, T_earth_from_vessel) -> TruthPoints:
    """True pixel positions and visibility of every target point for one vessel pose.

    Parameters
    ----------
    scene : Scene
    T_earth_from_vessel : ndarray (4, 4)
        The vessel's pose in earth axes.
    """
    T_ev = np.asarray(T_earth_from_vessel, dtype=float)
    T_cv = scene.T_cam_from_earth @ T_ev
    targets, points, P_v = [], [], []
    for tgt in scene.vessel.targets:
        for name, p in tgt.points_m.items():
            targets.append(tgt.name)
            points.append(name)
            P_v.append(p)
    P_v = np.array(P_v).reshape(-1, 3)
    P_c = P_v @ T_cv[:3, :3].T + T_cv[:3, 3]
    xy = scene.camera.project(P_c)
    w, h = scene.camera.image_size_wh
    P_e = P_v @ T_ev[:3, :3].T + T_ev[:3, 3]
    # The surface hides only what the renderer cuts at the water line (a hull's points, or
    # points on no body); other bodies are drawn over the surface wherever they are.
    cut_at_water = np.array([_cut_at_water(scene, t, p) for t, p in zip(targets, points)], dtype=bool)
    vis = (P_c[:, 2] > _NEAR_M) & ~(cut_at_water & (P_e[:, 2] < scene.surface.level_m - 1e-12))
    vis &= (xy[:, 0] >= -0.5) & (xy[:, 0] <= w - 0.5) & (xy[:, 1] >= -0.5) & (xy[:, 1] <= h - 0.5)
    eye_e = -scene.T_cam_from_earth[:3, :3].T @ scene.T_cam_from_earth[:3, 3]
    eye_v = T_ev[:3, :3].T @ (eye_e - T_ev[:3, 3])
    for i, (tname, pname) in enumerate(zip(targets, points)):
        vis[i] = vis[i] and _unobstructed(scene, tname, pname, P_v[i], eye_v)
    return TruthPoints(tuple(targets), tuple(points), xy, vis)


def _own_body(scene: Scene, tname: str, pname: str) -> Body | None:
    """The body one of whose vertices is this target point, if any."""
    for body in scene.bodies:
        if body.target == tname and body.point_names is not None and pname in body.point_names:
            return body
    return None


def _cut_at_water(scene: Scene, tname: str, pname: str) -> bool:
    body = _own_body(scene, tname, pname)
    return body is None or body.clip_at_water


def _unobstructed(scene: Scene, tname: str, pname: str, p_v: np.ndarray, eye_v: np.ndarray) -> bool:
    """On a front face of its own body, and the line of sight meets no other body."""
    own = _own_body(scene, tname, pname)
    if own is not None:
        k = own.point_names.index(pname)
        facing = own.normals @ eye_v - own.offsets_m > 0
        if not any(facing[f] for f, face in enumerate(own.faces) if k in face):
            return False
    return not any(_segment_hits_body(eye_v, p_v, b) for b in scene.bodies if b is not own)


def _segment_hits_body(a: np.ndarray, b: np.ndarray, body: Body, eps: float = 1e-9) -> bool:
    """Whether the segment a->b passes through the interior of a convex body (Cyrus-Beck).

    The far end is excluded, so a point lying on the body's surface (a cube's bottom
    corner on the deck) is not hidden by that body.
    """
    num = body.offsets_m - body.normals @ a
    den = body.normals @ (b - a)
    s_in, s_out = 0.0, 1.0 - 1e-7
    for nu, de in zip(num, den):
        if abs(de) < 1e-15:
            if nu < 0:
                return False  # parallel to this face and outside it
            continue
        s = nu / de
        if de < 0:
            s_in = max(s_in, s)
        else:
            s_out = min(s_out, s)
        if s_in > s_out - eps:
            return False
    return True
