"""Model-based pose refinement: the pose that lays the model's edges onto the image edges.

The corner solve (joint.py) uses each corner as the intersection of its measured edge
lines, with one scalar uncertainty. This refinement goes one step closer to the image, as
ViSP's model-based tracker does: it optimises the pose directly so that every visible
model edge, projected, lies on the straight line fitted to that edge's image points. Edges
whose corners could not be intersected (only one of their neighbours measured) still
count, and each edge is weighted by what its fit really knows: its offset well, its
direction less well the shorter it is.

Per measured edge with fitted line ``n . x = d`` (undistorted pixels; offset standard
deviation ``sigma_d`` at the centroid of its ``N`` points spread over ``L_eff`` pixels) and
the model edge's projected end points ``a``, ``b`` (ideal camera, undistorted pixels), with
``r_a = n . a - d`` and ``r_b = n . b - d``, two independent residuals:

- offset: ``(r_a + r_b) / 2 / sigma_d``: the line's position at its middle;
- direction: ``(r_b - r_a) / (sigma_d * sqrt(12) * L / L_eff)``: a fitted slope's standard
  deviation is ``sqrt(12) sigma_d / L_eff`` for evenly spread points, over the model
  edge's projected length ``L``.

Points without edges (KLT-tracked ``points`` targets) add their reprojection residuals
weighted by their own uncertainty, so all targets stay in one solve. Gauss-Newton with the
exact Jacobian, the rotation updated on the left (``R <- exp([w]x) R``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import CameraModel

__all__ = ["EdgeObs", "EdgePose", "refine_pose_on_edges", "LINE_SIGMA_SCALE", "MIN_LINE_SIGMA_PX"]

#: A line fit's own offset statistics are optimistic: compression makes the errors along an
#: edge correlated. On the H.264 benchmark clips (1080p, crf 20) each edge's real
#: frame-to-frame offset scatter is 3-5 times its fit's standard deviation, the ratio alike
#: for long and short, strong and weak edges. So an edge is weighted by that deviation
#: scaled by LINE_SIGMA_SCALE, floored at MIN_LINE_SIGMA_PX: short or poorly fitted edges
#: count less, as they should. Measured per-frame error (camera known, 3 seeds, with the
#: hull's sheer line): surge 0.48-0.55 mm with the earlier flat weighting (floor 0.1 px),
#: 0.40-0.44 mm with this one.
LINE_SIGMA_SCALE = 3.0
MIN_LINE_SIGMA_PX = 0.03
#: Gauss-Newton stops after a step smaller than this (rad and m; see _gauss_newton).
GN_STOP = 1e-5


@dataclass(frozen=True)
class EdgeObs:
    """One measured model edge.

    Attributes
    ----------
    target : str
    ends_m : ndarray (2, 3)
        The model edge's end points in vessel axes, metres.
    normal : ndarray (2,), offset : float
        The fitted image line ``normal . x = offset``, undistorted pixels.
    sigma_px : float
        Standard deviation of ``offset``, pixels.
    length_px : float
        Length of image edge the line's points spread over, pixels.
    strength : float
        The edge's peak gradient, grey levels per pixel (its contrast; for
        ``refine_pose_on_edges``' ``contrast_px``); inf when unknown.
    """

    target: str
    ends_m: np.ndarray
    normal: np.ndarray
    offset: float
    sigma_px: float
    length_px: float
    strength: float = float("inf")


@dataclass(frozen=True)
class EdgePose:
    """Result of :func:`refine_pose_on_edges`: T_cam_from_vessel = (R, t), metres.

    ``edge_offsets_px``: each kept edge's distance from its line at its middle, pixels;
    ``kept``: which of the given edges were kept (outliers are dropped once).
    """

    R: np.ndarray
    t: np.ndarray
    edge_offsets_px: np.ndarray
    kept: np.ndarray
    iterations: int


def _ideal(K: np.ndarray, Pc: np.ndarray) -> np.ndarray:
    z = Pc[..., 2:3]
    return np.concatenate([K[0, 0] * Pc[..., 0:1] / z + K[0, 2], K[1, 1] * Pc[..., 1:2] / z + K[1, 2]], axis=-1)


class _Problem:
    def __init__(self, edges: list[EdgeObs], pts_m, pts_und_px, pts_sigma, K, contrast_px: float = 0.0) -> None:
        self.K = K
        self.ends = np.array([e.ends_m for e in edges]).reshape(-1, 2, 3)
        self.n = np.array([e.normal for e in edges]).reshape(-1, 2)
        self.d = np.array([e.offset for e in edges])
        self.sd = np.maximum(LINE_SIGMA_SCALE * np.array([e.sigma_px for e in edges]), MIN_LINE_SIGMA_PX)
        if contrast_px > 0:
            # The background's own gradients beside an edge move its line by about their
            # size over the edge's contrast: an error that more frames do not average out.
            self.sd = np.hypot(self.sd, contrast_px / np.array([max(e.strength, 1e-3) for e in edges]))
        self.leff = np.maximum(np.array([e.length_px for e in edges]), 1.0)
        self.X = np.asarray(pts_m, dtype=float).reshape(-1, 3)
        self.uv = np.asarray(pts_und_px, dtype=float).reshape(-1, 2)
        self.w = 1.0 / np.maximum(np.asarray(pts_sigma, dtype=float).reshape(-1), 1e-3)

    def edge_offsets(self, R: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Each edge's projected ends' distances from its line (E, 2), pixels."""
        ab = _ideal(self.K, self.ends @ R.T + t)
        return np.einsum("eij,ej->ei", ab, self.n) - self.d[:, None]

    def _project(self, P: np.ndarray, R: np.ndarray, t: np.ndarray):
        """Ideal pixels of vessel-axis points P (..., 3) and their Jacobian (..., 2, 6) with
        respect to (w, dt) of the update R <- exp([w]x) R, t <- t + dt."""
        RP = P @ R.T
        Pc = RP + t
        fx, fy = self.K[0, 0], self.K[1, 1]
        z = Pc[..., 2]
        uv = _ideal(self.K, Pc)
        dpc = np.zeros(P.shape[:-1] + (2, 3))
        dpc[..., 0, 0] = fx / z
        dpc[..., 0, 2] = -fx * Pc[..., 0] / z**2
        dpc[..., 1, 1] = fy / z
        dpc[..., 1, 2] = -fy * Pc[..., 1] / z**2
        # d(Pc)/dw = -[RP]x: the columns are e_k x RP.
        skew = np.zeros(P.shape[:-1] + (3, 3))
        skew[..., 0, 1], skew[..., 0, 2] = RP[..., 2], -RP[..., 1]
        skew[..., 1, 0], skew[..., 1, 2] = -RP[..., 2], RP[..., 0]
        skew[..., 2, 0], skew[..., 2, 1] = RP[..., 1], -RP[..., 0]
        J = np.concatenate([dpc @ skew, dpc], axis=-1)
        return uv, J

    def linearise(self, R: np.ndarray, t: np.ndarray, keep: np.ndarray):
        """Weighted residuals and their exact Jacobian (rows: kept edges' offset and direction
        terms, then the points' x and y)."""
        ends = self.ends[keep]
        ab, J = self._project(ends, R, t)                       # (E, 2, 2), (E, 2, 2, 6)
        n, d, sd, leff = self.n[keep], self.d[keep], self.sd[keep], self.leff[keep]
        r = np.einsum("eij,ej->ei", ab, n) - d[:, None]          # (E, 2)
        dr = np.einsum("eijk,ej->eik", J, n)                     # (E, 2, 6)
        diff = ab[:, 1] - ab[:, 0]
        length = np.maximum(np.linalg.norm(diff, axis=1), 1e-9)
        dlen = np.einsum("ei,eik->ek", diff, J[:, 1] - J[:, 0]) / length[:, None]
        mid = (r[:, 0] + r[:, 1]) / 2 / sd
        dmid = (dr[:, 0] + dr[:, 1]) / 2 / sd[:, None]
        c = sd * np.sqrt(12.0) / leff
        rise = r[:, 1] - r[:, 0]
        slope = rise / (c * length)
        dslope = ((dr[:, 1] - dr[:, 0]) * length[:, None] - rise[:, None] * dlen) / (c * length**2)[:, None]
        res, jac = [mid, slope], [dmid, dslope]
        if self.X.shape[0]:
            uv, Jp = self._project(self.X, R, t)
            res.append(((uv - self.uv) * self.w[:, None]).reshape(-1))
            jac.append((Jp * self.w[:, None, None]).reshape(-1, 6))
        return np.concatenate(res), np.concatenate(jac)


def _gauss_newton(prob: _Problem, R: np.ndarray, t: np.ndarray, keep: np.ndarray, max_iterations: int):
    it = 0
    for it in range(1, max_iterations + 1):
        r0, J = prob.linearise(R, t, keep)
        step, *_ = np.linalg.lstsq(J, -r0, rcond=None)
        R = cv2.Rodrigues(step[:3])[0] @ R
        t = t + step[3:]
        # Convergence is quadratic: on the 1080p benchmark clip the steps are <= 2.5e-3, then
        # <= 2e-6, then <= 6e-10 (rad and m). After a step under GN_STOP the next would be
        # ~1e-9, a thousandth of the noise (1e-6): it is not worth another linearisation.
        if np.abs(step).max() < GN_STOP:
            break
    return R, t, it


def refine_pose_on_edges(edges: list[EdgeObs], camera: CameraModel, R0, t0, points_m=None,
                         points_px=None, points_sigma_px=None, max_iterations: int = 6,
                         outlier_px: float = 1.0, max_outliers: int = 3, contrast_px: float = 0.0) -> EdgePose:
    """Refine T_cam_from_vessel so that the projected model edges lie on the measured lines.

    Parameters
    ----------
    edges : list of EdgeObs
        At least 3 (with points, fewer are fine as long as the problem has >= 6 residuals).
    camera : CameraModel
    R0, t0 : initial pose (a corner solve's).
    points_m, points_px, points_sigma_px : optional (P, 3), (P, 2) raw pixels, (P,)
        Points without edges, solved with the edges (KLT-tracked targets).
    outlier_px, max_outliers : float, int
        An edge whose middle lies further than ``max(outlier_px, 4 x median)`` from its line
        is dropped, the worst first, at most ``max_outliers`` of them.
    contrast_px : float
        0 (the default), or: each edge's offset is given, in quadrature with its fit's
        scaled deviation, a systematic uncertainty of ``contrast_px / strength`` pixels
        (``strength``, its contrast, in grey levels per pixel). A textured background beside
        a silhouette adds its gradients to the edge's profile and moves the line by about
        their size over the edge's contrast, the same in every frame of a still scene (on
        the static tests' floor, 0.06-0.09 px on the dark side faces' 7 grey levels per
        pixel): the still-image measurement (``TrackerConfig.still``) uses 1.0.
    """
    if not (np.isfinite(contrast_px) and contrast_px >= 0):
        raise ValueError(f"contrast_px must be finite and >= 0, got {contrast_px}")
    K = camera.camera_matrix
    P = np.empty((0, 3)) if points_m is None else np.asarray(points_m, dtype=float).reshape(-1, 3)
    und = np.empty((0, 2)) if points_px is None or len(P) == 0 else camera.undistorted_pixels(points_px)
    sig = np.empty(0) if points_sigma_px is None else points_sigma_px
    prob = _Problem(edges, P, und, sig, K, contrast_px)
    if 2 * len(edges) + 2 * len(P) < 6:
        raise ValueError(f"{len(edges)} edges and {len(P)} points cannot fix a pose (need >= 6 residuals)")
    R = np.asarray(R0, dtype=float).reshape(3, 3)
    t = np.asarray(t0, dtype=float).reshape(3)
    keep = np.ones(len(edges), bool)
    R, t, it = _gauss_newton(prob, R, t, keep, max_iterations)
    # Outliers, worst first (an edge far off its line: a wrong edge caught by the search, an
    # occluding object): one bad edge spreads its pull over its neighbours, so only the
    # worst is dropped before solving again.
    for _ in range(max_outliers):
        r = prob.edge_offsets(R, t)
        mid = np.where(keep, np.abs(r.mean(axis=1)), 0.0)
        limit = max(outlier_px, 4 * float(np.median(mid[keep])))
        worst = int(np.argmax(mid))
        if mid[worst] <= limit or keep.sum() <= 3:
            break
        keep[worst] = False
        R, t, more = _gauss_newton(prob, R, t, keep, max_iterations)
        it += more
    r = prob.edge_offsets(R, t)
    return EdgePose(R, t.copy(), r.mean(axis=1), keep, it)
