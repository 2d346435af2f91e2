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
weighted by their own uncertainty, so all targets stay in one solve. Gauss-Newton on
(rotation vector, translation), Jacobian by central differences (a few dozen residuals).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import CameraModel

__all__ = ["EdgeObs", "EdgePose", "refine_pose_on_edges", "MIN_LINE_SIGMA_PX"]

#: Floor on a line's offset standard deviation. Compression makes the errors along an edge
#: correlated, so a fit's own statistics are optimistic; on the H.264 benchmark clip the
#: refinement is best (and flat) with floors from 0.1 px up, i.e. with edges weighted nearly
#: alike (0.03 px: surge RMSE 0.88 mm; 0.05: 0.80; 0.1: 0.65; 0.2 and 0.5: 0.65).
MIN_LINE_SIGMA_PX = 0.1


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
    """

    target: str
    ends_m: np.ndarray
    normal: np.ndarray
    offset: float
    sigma_px: float
    length_px: float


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
    def __init__(self, edges: list[EdgeObs], pts_m, pts_und_px, pts_sigma, K) -> None:
        self.K = K
        self.ends = np.array([e.ends_m for e in edges]).reshape(-1, 2, 3)
        self.n = np.array([e.normal for e in edges]).reshape(-1, 2)
        self.d = np.array([e.offset for e in edges])
        self.sd = np.maximum(np.array([e.sigma_px for e in edges]), MIN_LINE_SIGMA_PX)
        self.leff = np.maximum(np.array([e.length_px for e in edges]), 1.0)
        self.X = np.asarray(pts_m, dtype=float).reshape(-1, 3)
        self.uv = np.asarray(pts_und_px, dtype=float).reshape(-1, 2)
        self.w = 1.0 / np.maximum(np.asarray(pts_sigma, dtype=float).reshape(-1), 1e-3)

    def edge_terms(self, x: np.ndarray):
        R = cv2.Rodrigues(x[:3])[0]
        ab = _ideal(self.K, self.ends @ R.T + x[3:])
        r = np.einsum("eij,ej->ei", ab, self.n) - self.d[:, None]
        length = np.linalg.norm(ab[:, 1] - ab[:, 0], axis=1)
        return r, length, R

    def residuals(self, x: np.ndarray, keep: np.ndarray) -> np.ndarray:
        r, length, R = self.edge_terms(x)
        mid = (r[:, 0] + r[:, 1]) / 2 / self.sd
        slope = (r[:, 1] - r[:, 0]) / (self.sd * np.sqrt(12.0) * length / self.leff)
        out = [mid[keep], slope[keep]]
        if self.X.shape[0]:
            uv = _ideal(self.K, self.X @ R.T + x[3:])
            out.append(((uv - self.uv) * self.w[:, None]).reshape(-1))
        return np.concatenate(out)


def _gauss_newton(prob: _Problem, x: np.ndarray, keep: np.ndarray, max_iterations: int):
    it = 0
    h = np.array([1e-7] * 3 + [1e-7] * 3)
    for it in range(1, max_iterations + 1):
        r0 = prob.residuals(x, keep)
        J = np.empty((r0.size, 6))
        for k in range(6):
            dx = np.zeros(6)
            dx[k] = h[k]
            J[:, k] = (prob.residuals(x + dx, keep) - prob.residuals(x - dx, keep)) / (2 * h[k])
        step, *_ = np.linalg.lstsq(J, -r0, rcond=None)
        x = x + step
        if np.abs(step).max() < 1e-11:
            break
    return x, it


def refine_pose_on_edges(edges: list[EdgeObs], camera: CameraModel, R0, t0, points_m=None,
                         points_px=None, points_sigma_px=None, max_iterations: int = 6,
                         outlier_px: float = 1.0, max_outliers: int = 3) -> EdgePose:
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
    """
    K = camera.camera_matrix
    P = np.empty((0, 3)) if points_m is None else np.asarray(points_m, dtype=float).reshape(-1, 3)
    und = np.empty((0, 2)) if points_px is None or len(P) == 0 else camera.undistorted_pixels(points_px)
    sig = np.empty(0) if points_sigma_px is None else points_sigma_px
    prob = _Problem(edges, P, und, sig, K)
    if 2 * len(edges) + 2 * len(P) < 6:
        raise ValueError(f"{len(edges)} edges and {len(P)} points cannot fix a pose (need >= 6 residuals)")
    x = np.concatenate([cv2.Rodrigues(np.asarray(R0, dtype=float))[0].reshape(3), np.asarray(t0, float).reshape(3)])
    keep = np.ones(len(edges), bool)
    x, it = _gauss_newton(prob, x, keep, max_iterations)
    # Outliers, worst first (an edge far off its line: a wrong edge caught by the search, an
    # occluding object): one bad edge spreads its pull over its neighbours, so only the
    # worst is dropped before solving again.
    for _ in range(max_outliers):
        r, _, _ = prob.edge_terms(x)
        mid = np.where(keep, np.abs(r.mean(axis=1)), 0.0)
        limit = max(outlier_px, 4 * float(np.median(mid[keep])))
        worst = int(np.argmax(mid))
        if mid[worst] <= limit or keep.sum() <= 3:
            break
        keep[worst] = False
        x, more = _gauss_newton(prob, x, keep, max_iterations)
        it += more
    r, _, _ = prob.edge_terms(x)
    R = cv2.Rodrigues(x[:3])[0]
    return EdgePose(R, x[3:].copy(), r.mean(axis=1), keep, it)
