"""The calibrated pinhole camera with OpenCV's lens-distortion model.

Image coordinates are pixels of the raw (distorted) image, x right, y down, origin at the
centre of the top-left pixel. Camera axes are OpenCV's: x right, y down, z forward.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["CameraModel"]

_VALID_DIST_LENGTHS = (4, 5, 8, 12, 14)


@dataclass(frozen=True)
class CameraModel:
    """One calibrated camera.

    Attributes
    ----------
    camera_matrix : ndarray, shape (3, 3)
        Intrinsics ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    dist_coeffs : ndarray, shape (n,)
        OpenCV's order (k1, k2, p1, p2[, k3[, k4, k5, k6[, s1..s4[, tx, ty]]]]), n in
        {4, 5, 8, 12, 14}.
    image_size_wh : tuple of int
        (width, height) in pixels of the images the calibration is valid for.
    rms_px : float or None
        The calibration's reprojection error, when known.
    """

    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    image_size_wh: tuple[int, int]
    rms_px: float | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        K = np.asarray(self.camera_matrix, dtype=float)
        if K.shape != (3, 3):
            raise ValueError(f"camera_matrix must have shape (3, 3), got {K.shape}")
        if not (K[0, 0] > 0 and K[1, 1] > 0) or not np.allclose(K[2], [0, 0, 1]):
            raise ValueError("camera_matrix must have fx, fy > 0 and last row [0, 0, 1]")
        if K[0, 1] != 0 or K[1, 0] != 0:
            # OpenCV's projection (and so every calibration and solver here) has no skew.
            raise ValueError(f"camera_matrix must have zero skew (OpenCV's model), got K[0][1] = {K[0, 1]}")
        d = np.asarray(self.dist_coeffs, dtype=float).reshape(-1)
        if d.size not in _VALID_DIST_LENGTHS:
            raise ValueError(
                f"dist_coeffs must have 4, 5, 8, 12 or 14 numbers, got {d.size}"
            )
        w, h = (int(v) for v in self.image_size_wh)
        if w <= 0 or h <= 0:
            raise ValueError(f"image_size_wh must be positive, got {self.image_size_wh}")
        K.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "camera_matrix", K)
        object.__setattr__(self, "dist_coeffs", d)
        object.__setattr__(self, "image_size_wh", (w, h))

    @property
    def fx(self) -> float:
        return float(self.camera_matrix[0, 0])

    @property
    def fy(self) -> float:
        return float(self.camera_matrix[1, 1])

    @property
    def cx(self) -> float:
        return float(self.camera_matrix[0, 2])

    @property
    def cy(self) -> float:
        return float(self.camera_matrix[1, 2])

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist_coeffs != 0))

    def project(self, points_cam_m) -> np.ndarray:
        """Project points given in camera axes (N, 3), metres, to raw pixels (N, 2)."""
        P = np.asarray(points_cam_m, dtype=float).reshape(-1, 3)
        if P.shape[0] == 0:
            return np.empty((0, 2))
        if self.dist_coeffs.size > 8:
            xy, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), self.camera_matrix, self.dist_coeffs)
            return xy.reshape(-1, 2)
        return self._project_numpy(P)

    def _project_numpy(self, P: np.ndarray) -> np.ndarray:
        """OpenCV's model for up to 8 coefficients (k1 k2 p1 p2 k3 k4 k5 k6), vectorised.

        Same equations as ``cv2.projectPoints`` (a test checks them against it) without its
        per-call Jacobian work, which dominates for the few hundred points of a frame.
        """
        d = np.zeros(8)
        d[: self.dist_coeffs.size] = self.dist_coeffs
        k1, k2, p1, p2, k3, k4, k5, k6 = d
        x = P[:, 0] / P[:, 2]
        y = P[:, 1] / P[:, 2]
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        K = self.camera_matrix
        return np.column_stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]])

    def project_pose(self, points_obj_m, R_cam_from_obj, t_cam_from_obj) -> np.ndarray:
        """Project object-frame points (N, 3) seen with pose (R, t) to raw pixels (N, 2)."""
        P = np.asarray(points_obj_m, dtype=float).reshape(-1, 3)
        Pc = P @ np.asarray(R_cam_from_obj, dtype=float).T + np.asarray(t_cam_from_obj, dtype=float)
        return self.project(Pc)

    def normalized_from_pixels(self, xy_px, iterations: int = 50) -> np.ndarray:
        """Undistort raw pixels (N, 2) to normalised image coordinates (x/z, y/z), (N, 2).

        Uses an iterative inversion with an explicit stopping rule (OpenCV otherwise runs
        only 5 fixed iterations, too few for strong distortion).
        """
        xy = np.asarray(xy_px, dtype=float).reshape(-1, 1, 2)
        if xy.shape[0] == 0:
            return np.empty((0, 2))
        if not self.has_distortion:
            K = self.camera_matrix
            n = (xy.reshape(-1, 2) - [K[0, 2], K[1, 2]]) / [K[0, 0], K[1, 1]]
            return n
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iterations, 1e-12)
        out = cv2.undistortPoints(xy, self.camera_matrix, self.dist_coeffs, None, None, None, crit)
        return out.reshape(-1, 2)

    def undistorted_pixels(self, xy_px) -> np.ndarray:
        """Raw pixels (N, 2) to the pixels of an ideal distortion-free camera with the same K."""
        n = self.normalized_from_pixels(xy_px)
        K = self.camera_matrix
        return n * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
