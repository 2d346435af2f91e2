"""Pose of a rigid target from 2-D/3-D point correspondences, every solver behind one call.

``solve_pose`` returns ``T_cam_from_object`` (maps object-axis points into OpenCV camera
axes: x right, y down, z forward) and its reprojection residuals in raw pixels.

Solvers (``SOLVERS``):

- ``sqpnp``: OpenCV's SQPnP (Terzakis & Lourakis 2020), globally optimal, any
  configuration, >= 3 points. The default, with LM refinement (see the benchmark below).
- ``epnp``: OpenCV's EPnP, closed form, >= 4 points (inaccurate with exactly 4).
- ``iterative``: OpenCV's DLT start + LM; >= 6 non-coplanar points, 4 coplanar, or 3
  with a ``guess`` (then ``useExtrinsicGuess``).
- ``posit``: this project's POSIT (:mod:`vesselmotion.vision.posit`), >= 4 non-coplanar
  points, on undistorted normalised points.
- ``ippe``: OpenCV's IPPE, coplanar targets only, >= 4 points.

Lens distortion: the OpenCV solvers are given K and the distortion coefficients; POSIT is
given the undistorted normalised points. LM refinement (``cv2.solvePnPRefineLM``) always
minimises the raw-pixel reprojection error with the full camera model.

Benchmark that chose the default (500 seeded random oblique scenes: two 8-cm cubes 1.1 m
apart, 16 corners, camera 2.5-3.5 m away looking down 15-45 deg from any azimuth, fx
1500 px at 1920x1080 with k1 = -0.12, Gaussian noise 0.1 px; RMSE of the position of the
object origin and of the rotation angle; no failures for any solver; times on 2 busy
cores)::

    solver      LM    position mm   angle deg   ms/pose
    sqpnp       no       1.646        0.0770      0.16
    sqpnp       yes      1.605        0.0755      0.34
    epnp        no       2.037        0.1323      0.20
    epnp        yes      1.605        0.0755      0.40
    iterative   no       1.605        0.0755      0.27
    iterative   yes      1.605        0.0755      0.37
    posit       no       3.046        0.1274      1.23
    posit       yes      1.605        0.0755      1.72

With LM every solver reaches the same (maximum-likelihood) pose; SQPnP is chosen because
it needs no start, handles planar and non-planar targets and 3+ points, and is fast.
``tests/vision/test_pose_solvers.py`` re-runs a smaller version of this benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import PoseError
from .camera import CameraModel
from .posit import posit

__all__ = ["PoseEstimate", "SolverConfig", "SOLVERS", "DEFAULT_SOLVER", "solve_pose"]

SOLVERS: tuple[str, ...] = ("sqpnp", "epnp", "iterative", "posit", "ippe")
DEFAULT_SOLVER = "sqpnp"

_CV_FLAGS = {
    "sqpnp": cv2.SOLVEPNP_SQPNP,
    "epnp": cv2.SOLVEPNP_EPNP,
    "iterative": cv2.SOLVEPNP_ITERATIVE,
    "ippe": cv2.SOLVEPNP_IPPE,
}
# RANSAC's minimal samples are 5-point EPnP; with fewer than 6 points nothing can be
# rejected (and OpenCV 5 returns wrong poses for 5 coplanar points).
_MIN_POINTS_RANSAC = 6
_LM_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
_PLANARITY_TOL = 1e-6
_RANSAC_ITERATIONS = 200
_RANSAC_CONFIDENCE = 0.999


@dataclass(frozen=True)
class PoseEstimate:
    """One pose.

    Attributes
    ----------
    R : ndarray, shape (3, 3)
        Rotation camera-from-object.
    t : ndarray, shape (3,)
        Translation camera-from-object, metres (the object origin in camera axes).
    rms_px : float
        RMS reprojection error over the inliers, raw pixels.
    n_points : int
        Number of points used for the pose (the inliers).
    inliers : ndarray of bool, shape (N,)
        Which input points were used (all True without RANSAC).
    solver : str
        What ran, e.g. ``"sqpnp+lm"``, ``"epnp+ransac+lm"``.
    residuals_px : ndarray, shape (N,)
        Reprojection distance of every input point, raw pixels (outliers included).
    """

    R: np.ndarray
    t: np.ndarray
    rms_px: float
    n_points: int
    inliers: np.ndarray
    solver: str
    residuals_px: np.ndarray

    def __post_init__(self) -> None:
        R = np.asarray(self.R, dtype=float)
        t = np.asarray(self.t, dtype=float).reshape(-1)
        if R.shape != (3, 3):
            raise ValueError(f"R must have shape (3, 3), got {R.shape}")
        if t.shape != (3,):
            raise ValueError(f"t must have shape (3,), got {t.shape}")
        inl = np.asarray(self.inliers, dtype=bool).reshape(-1)
        res = np.asarray(self.residuals_px, dtype=float).reshape(-1)
        if inl.shape != res.shape:
            raise ValueError(
                f"inliers {inl.shape} and residuals_px {res.shape} must have the same shape"
            )
        for name, arr in (("R", R), ("t", t), ("inliers", inl), ("residuals_px", res)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)


@dataclass(frozen=True)
class SolverConfig:
    """How to solve a pose.

    Attributes
    ----------
    method : str
        One of ``SOLVERS``.
    refine : bool
        Polish the solver's answer by Levenberg-Marquardt on the raw-pixel error.
    ransac : bool
        Reject outliers by ``cv2.solvePnPRansac`` first (needs >= 6 points).
    ransac_threshold_px : float
        RANSAC inlier threshold, raw pixels.
    """

    method: str = DEFAULT_SOLVER
    refine: bool = True
    ransac: bool = False
    ransac_threshold_px: float = 2.0

    def __post_init__(self) -> None:
        if self.method not in SOLVERS:
            raise PoseError(
                f"unknown pose solver {self.method!r}; choose one of {', '.join(SOLVERS)}"
            )
        if not self.ransac_threshold_px > 0:
            raise PoseError(f"ransac_threshold_px must be > 0, got {self.ransac_threshold_px}")


def solve_pose(
    object_pts_m,
    image_pts_px,
    camera: CameraModel,
    config: SolverConfig = SolverConfig(),
    guess: tuple[np.ndarray, np.ndarray] | None = None,
) -> PoseEstimate:
    """Estimate ``T_cam_from_object`` from N matched points.

    Parameters
    ----------
    object_pts_m : array-like, shape (N, 3)
        Points in object axes, metres.
    image_pts_px : array-like, shape (N, 2)
        Their raw (distorted) image positions, pixels.
    camera : CameraModel
    config : SolverConfig
    guess : (R (3, 3), t (3,)) or None
        A prior pose (e.g. the previous frame's); used by ``iterative`` as its start.

    Raises
    ------
    PoseError
        Too few points for the method (the message gives the count needed), shape
        mismatch, a configuration the method cannot handle, or a solver failure.
    """
    obj, img = _validated(object_pts_m, image_pts_px)
    planar = _is_planar(obj)
    _check_count(len(obj), config, planar, guess is not None)
    inliers = np.ones(len(obj), dtype=bool)
    name = config.method
    if config.ransac:
        inliers = _ransac_inliers(obj, img, camera, config)
        _check_count(int(inliers.sum()), config, planar, guess is not None, "RANSAC inliers")
        name += "+ransac"
    R, t = _solve(obj[inliers], img[inliers], camera, config.method, guess)
    if config.refine:
        R, t = _refine_lm(obj[inliers], img[inliers], camera, R, t)
        name += "+lm"
    residuals = np.linalg.norm(camera.project_pose(obj, R, t) - img, axis=1)
    rms = float(np.sqrt(np.mean(residuals[inliers] ** 2)))
    return PoseEstimate(R, t, rms, int(inliers.sum()), inliers, name, residuals)


def _validated(object_pts_m, image_pts_px) -> tuple[np.ndarray, np.ndarray]:
    obj = np.ascontiguousarray(np.asarray(object_pts_m, dtype=float).reshape(-1, 3))
    img = np.ascontiguousarray(np.asarray(image_pts_px, dtype=float).reshape(-1, 2))
    if obj.shape[0] != img.shape[0]:
        raise PoseError(
            f"got {obj.shape[0]} object points but {img.shape[0]} image points; "
            "they must correspond one to one"
        )
    if not (np.all(np.isfinite(obj)) and np.all(np.isfinite(img))):
        raise PoseError("points contain NaN or infinite values; drop unseen points first")
    return obj, img


def _is_planar(obj: np.ndarray) -> bool:
    """True for >= 4 coplanar points (fewer cannot show that a target is planar)."""
    if len(obj) < 4:
        return False
    sv = np.linalg.svd(obj - obj.mean(axis=0), compute_uv=False)
    return bool(sv[0] == 0 or sv[2] < _PLANARITY_TOL * sv[0])


def _min_points(method: str, planar: bool, has_guess: bool) -> int:
    if method == "sqpnp":
        return 3
    if method == "iterative":
        return 3 if has_guess else (4 if planar else 6)
    return 4


def _check_count(n: int, config: SolverConfig, planar: bool, has_guess: bool, what="points"):
    need = _min_points(config.method, planar, has_guess)
    if config.ransac:
        need = max(need, _MIN_POINTS_RANSAC)
    if n < need:
        extra = " with RANSAC" if config.ransac else ""
        hint = (" (4 if coplanar, 3 with a guess)"
                if config.method == "iterative" and need == 6 and not has_guess else "")
        raise PoseError(
            f"solver {config.method}{extra} needs at least {need} {what}{hint}, got {n}"
        )
    if config.method == "ippe" and not planar:
        raise PoseError("solver ippe needs coplanar object points; use sqpnp for a 3-D target")
    if config.method == "posit" and planar:
        raise PoseError("solver posit needs non-coplanar object points; use ippe or sqpnp")


def _solve(obj, img, camera: CameraModel, method: str, guess):
    if method == "posit":
        res = posit(obj, camera.normalized_from_pixels(img))
        if not res.converged:
            raise PoseError(
                f"POSIT did not converge in {res.iterations} iterations (strong perspective "
                "or few points); use sqpnp"
            )
        return res.R, res.t
    K, dist = camera.camera_matrix, camera.dist_coeffs
    try:
        if method == "iterative" and guess is not None:
            rvec0 = cv2.Rodrigues(np.asarray(guess[0], dtype=float))[0]
            tvec0 = np.asarray(guess[1], dtype=float).reshape(3, 1).copy()
            ok, rvec, tvec = cv2.solvePnP(
                obj, img, K, dist, rvec0, tvec0, True, flags=cv2.SOLVEPNP_ITERATIVE
            )
        else:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=_CV_FLAGS[method])
    except cv2.error as err:
        raise PoseError(f"solver {method} failed: {err.err or err}") from None
    if not ok or rvec is None or not np.all(np.isfinite(tvec)):
        raise PoseError(f"solver {method} found no pose for these {len(obj)} points")
    return cv2.Rodrigues(rvec)[0], tvec.reshape(3)


def _refine_lm(obj, img, camera: CameraModel, R, t):
    rvec = cv2.Rodrigues(np.asarray(R, dtype=float))[0]
    tvec = np.asarray(t, dtype=float).reshape(3, 1).copy()
    try:
        rvec, tvec = cv2.solvePnPRefineLM(
            obj, img, camera.camera_matrix, camera.dist_coeffs, rvec, tvec, _LM_CRITERIA
        )
    except cv2.error as err:
        raise PoseError(f"LM refinement failed: {err.err or err}") from None
    return cv2.Rodrigues(rvec)[0], tvec.reshape(3)


def _ransac_inliers(obj, img, camera: CameraModel, config: SolverConfig) -> np.ndarray:
    # POSIT has no OpenCV flag; its RANSAC step runs on SQPnP and POSIT then solves the
    # inliers itself, like every other method (RANSAC's own pose is not trusted).
    flag = _CV_FLAGS.get(config.method, cv2.SOLVEPNP_SQPNP)
    try:
        ok, _, _, idx = cv2.solvePnPRansac(
            obj,
            img,
            camera.camera_matrix,
            camera.dist_coeffs,
            iterationsCount=_RANSAC_ITERATIONS,
            reprojectionError=float(config.ransac_threshold_px),
            confidence=_RANSAC_CONFIDENCE,
            flags=flag,
        )
    except cv2.error as err:
        raise PoseError(f"RANSAC failed: {err.err or err}") from None
    if not ok or idx is None or len(idx) == 0:
        raise PoseError(
            f"RANSAC found no consistent pose within {config.ransac_threshold_px} px; "
            "check the point correspondences or raise the threshold"
        )
    mask = np.zeros(len(obj), dtype=bool)
    mask[np.asarray(idx).reshape(-1)] = True
    return mask
