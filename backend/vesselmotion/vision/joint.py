"""One weighted rigid-body solve for all targets of a vessel.

Points measured with different precision (edge-fitted cube corners at a few hundredths of a
pixel, KLT-tracked superstructure points at a few tenths) are combined by weighting each
reprojection residual with the inverse of the point's standard deviation. The solve is a
Gauss-Newton iteration on (rotation vector, translation) using OpenCV's analytic projection
Jacobians, started from a pose that is already close (the previous frame or a PnP solution).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import CameraModel

__all__ = ["WeightedPose", "refine_pose_weighted"]


@dataclass(frozen=True)
class WeightedPose:
    """Result of :func:`refine_pose_weighted`.

    Attributes
    ----------
    R : ndarray (3, 3), t : ndarray (3,)
        T_cam_from_object, metres.
    residuals_px : ndarray (N,)
        Reprojection error of each point, raw pixels.
    rms_px : float
        Root mean square of ``residuals_px``.
    iterations : int
    """

    R: np.ndarray
    t: np.ndarray
    residuals_px: np.ndarray
    rms_px: float
    iterations: int


def refine_pose_weighted(object_pts_m, image_pts_px, sigma_px, camera: CameraModel, R0, t0,
                         max_iterations: int = 8) -> WeightedPose:
    """Weighted least-squares pose refinement.

    Parameters
    ----------
    object_pts_m : ndarray (N, 3)
        Points in object (vessel) axes, metres. N >= 3.
    image_pts_px : ndarray (N, 2)
        Their measured raw-pixel positions.
    sigma_px : ndarray (N,)
        Standard deviation of each measurement, pixels (> 0).
    R0, t0 : initial T_cam_from_object.
    """
    X = np.ascontiguousarray(object_pts_m, dtype=float).reshape(-1, 3)
    uv = np.asarray(image_pts_px, dtype=float).reshape(-1, 2)
    w = 1.0 / np.maximum(np.asarray(sigma_px, dtype=float).reshape(-1), 1e-4)
    if X.shape[0] < 3 or uv.shape[0] != X.shape[0] or w.shape[0] != X.shape[0]:
        raise ValueError(f"need >= 3 matching points, got {X.shape[0]} object, {uv.shape[0]} image, {w.shape[0]} sigma")
    rvec = cv2.Rodrigues(np.asarray(R0, dtype=float))[0].reshape(3)
    tvec = np.asarray(t0, dtype=float).reshape(3).copy()
    K, dist = camera.camera_matrix, camera.dist_coeffs
    ww = np.repeat(w, 2)
    it = 0
    for it in range(1, max_iterations + 1):
        proj, J = cv2.projectPoints(X, rvec, tvec, K, dist)
        r = (proj.reshape(-1, 2) - uv).reshape(-1) * ww
        A = J[:, :6] * ww[:, None]
        step, *_ = np.linalg.lstsq(A, -r, rcond=None)
        rvec = rvec + step[:3]
        tvec = tvec + step[3:]
        if np.abs(step[:3]).max() < 1e-10 and np.abs(step[3:]).max() < 1e-10:
            break
    proj = cv2.projectPoints(X, rvec, tvec, K, dist)[0].reshape(-1, 2)
    res = np.linalg.norm(proj - uv, axis=1)
    R = cv2.Rodrigues(rvec)[0]
    return WeightedPose(R, tvec, res, float(np.sqrt(np.mean(res**2))), it)
