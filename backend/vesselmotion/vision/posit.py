"""POSIT: Pose from Orthography and Scaling with ITerations.

DeMenthon, D. F. & Davis, L. S. (1995), "Model-based object pose in 25 lines of code",
International Journal of Computer Vision 15, 123-141. This is the project's own
implementation (OpenCV 5 dropped its legacy ``cvPOSIT``).

The algorithm, with focal length 1 (normalised, undistorted image coordinates
``x = X/Z, y = Y/Z`` in camera axes) and a reference point ``M_0``:

1. Object matrix: rows ``A_i = M_i - M_0`` (i = 1..N-1); ``B = pinv(A)``, shape (3, N-1).
2. Start with ``w_i = 1`` (scaled orthographic projection: every point at depth ``Z0``).
3. Image vectors ``x'_i = x_i w_i - x_0``, ``y'_i = y_i w_i - y_0``;
   ``I = B x'``, ``J = B y'`` (the first two rows of ``R`` scaled by ``s = 1/Z0``).
4. ``s = (|I| + |J|) / 2``, ``Z0 = 1 / s``, ``i = I/|I|``, ``j = J/|J|``,
   ``k = i x j`` normalised.
5. ``w_i = 1 + (A_i . k) / Z0`` (the true ratio ``Z_i / Z0`` under the current pose);
   repeat from 3 until the image vectors change by less than ``eps``.
6. ``R`` = rows (i, j, k), made orthonormal by SVD with det +1; the reference point is at
   ``(x_0 Z0, y_0 Z0, Z0)`` in camera axes, hence ``t = Z0 (x_0, y_0, 1) - R M_0``.

Limits (why the project refines POSIT's answer with Levenberg-Marquardt, and why it is
not the default solver):

- It starts from a scaled orthographic projection, so it needs the object to be small
  compared with its distance; with strong perspective (wide-angle lens, object depth a
  large fraction of its range) or few points it converges slowly, to a wrong pose, or
  oscillates (``converged`` is then False). Measured on 200 seeded random noiseless
  scenes of 4-8 points in a 0.5-m box: 0.8-4 m away, it reached the true pose in 195
  (the 5 failures all had 4 points); 0.45-0.8 m away, only 172 (26 did not converge
  in 500 iterations, 2 converged to a wrong pose).
- The points must not be coplanar: ``A`` must have rank 3 (the coplanar variant of POSIT
  has two solutions per iteration and is not implemented here).
- It minimises no image-space error, so with noisy points its answer is worse than a
  least-squares solver's; one LM refinement after it recovers that accuracy.
- The reference point ``M_0`` must be an observed point (its image is needed); the
  result does not depend on which point is chosen when the data are exact, but with
  noise the reference point's error enters ``t`` directly, so a well-measured point near
  the centre of the object is the best choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PoseError
from ..motion.rotations import nearest_rotation

__all__ = ["PositResult", "posit"]

# Smallest singular value of the object matrix, relative to its largest, below which the
# points are treated as coplanar (or collinear): POSIT's pseudo-inverse then amplifies
# noise without bound.
_PLANARITY_TOL = 1e-6


@dataclass(frozen=True)
class PositResult:
    """The pose found by :func:`posit`.

    Attributes
    ----------
    R : ndarray, shape (3, 3)
        Rotation camera-from-object (proper: orthonormal, det +1).
    t : ndarray, shape (3,)
        Translation camera-from-object, in the units of the object points.
    iterations : int
        POSIT iterations run.
    converged : bool
        True when the image vectors changed by less than ``eps`` before ``max_iterations``.
    I, J : ndarray, shape (3,)
        The last iteration's raw vectors ``I = B x'``, ``J = B y'`` (units 1/length).
    z0 : float
        The last iteration's depth of the reference point, ``Z0 = 1/s``.
    """

    R: np.ndarray
    t: np.ndarray
    iterations: int
    converged: bool
    I: np.ndarray  # noqa: E741 - the paper's name
    J: np.ndarray
    z0: float


def posit(
    object_pts,
    image_pts_norm,
    max_iterations: int = 100,
    eps: float = 1e-12,
    reference_index: int = 0,
) -> PositResult:
    """Estimate a rigid object's pose from N >= 4 non-coplanar points by POSIT.

    Parameters
    ----------
    object_pts : array-like, shape (N, 3)
        Points in object axes (any length unit; ``t`` comes out in the same unit).
    image_pts_norm : array-like, shape (N, 2)
        Their NORMALISED, undistorted image coordinates ``(X/Z, Y/Z)`` in camera axes
        (use ``CameraModel.normalized_from_pixels``), i.e. focal length 1.
    max_iterations : int
        Upper bound on iterations.
    eps : float
        Convergence threshold on the largest change of an image vector component,
        normalised units (1e-12 ~ 1e-9 px for a 1000-px focal length).
    reference_index : int
        Which point is ``M_0``.

    Raises
    ------
    PoseError
        Fewer than 4 points, mismatched shapes, coplanar/collinear points, or all image
        points coincident.
    """
    M, xy = _validated(object_pts, image_pts_norm, reference_index)
    order = np.r_[reference_index, np.delete(np.arange(len(M)), reference_index)]
    M, xy = M[order], xy[order]
    A = M[1:] - M[0]
    # Divergence (huge or negative w) is detected explicitly, so overflow is not an error.
    with np.errstate(over="ignore", invalid="ignore"):
        iterations, converged, I_vec, J_vec = _iterate(A, xy, max_iterations, eps)
    i, j, k, z0 = _axes_and_depth(I_vec, J_vec)
    R = nearest_rotation(np.stack([i, j, k]))
    t = z0 * np.array([xy[0, 0], xy[0, 1], 1.0]) - R @ M[0]
    return PositResult(R, t, iterations, converged, I_vec, J_vec, float(z0))


def _iterate(A: np.ndarray, xy: np.ndarray, max_iterations: int, eps: float):
    """POSIT's loop; returns (iterations, converged, I, J) of the last valid iterate."""
    B = np.linalg.pinv(A)
    x, y = xy[1:, 0], xy[1:, 1]
    x0, y0 = xy[0]
    w = np.ones(len(A))
    prev, I_vec, J_vec = None, None, None
    for iterations in range(1, max_iterations + 1):
        vectors = np.stack([x * w - x0, y * w - y0])
        I_new, J_new = B @ vectors[0], B @ vectors[1]
        axes = _axes_and_depth(I_new, J_new)
        if axes is None:
            if I_vec is None:
                raise PoseError("POSIT: the image points coincide; the pose is undetermined")
            return iterations - 1, False, I_vec, J_vec  # diverged
        I_vec, J_vec = I_new, J_new
        if prev is not None and np.max(np.abs(vectors - prev)) < eps:
            return iterations, True, I_vec, J_vec
        _, _, k, z0 = axes
        w = 1.0 + (A @ k) / z0
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            return iterations, False, I_vec, J_vec  # a point behind the camera: diverging
        prev = vectors
    return max_iterations, False, I_vec, J_vec


def _validated(object_pts, image_pts_norm, reference_index: int):
    M = np.asarray(object_pts, dtype=float)
    xy = np.asarray(image_pts_norm, dtype=float)
    if M.ndim != 2 or M.shape[1] != 3:
        raise PoseError(f"POSIT: object points must have shape (N, 3), got {M.shape}")
    if xy.shape != (len(M), 2):
        raise PoseError(
            f"POSIT: image points must have shape ({len(M)}, 2) to match the object points, "
            f"got {xy.shape}"
        )
    if len(M) < 4:
        raise PoseError(f"POSIT needs at least 4 non-coplanar points, got {len(M)}")
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(xy))):
        raise PoseError("POSIT: points contain NaN or infinite values")
    if not 0 <= reference_index < len(M):
        raise PoseError(f"POSIT: reference_index {reference_index} outside 0..{len(M) - 1}")
    sv = np.linalg.svd(M - M[reference_index], compute_uv=False)
    if sv[0] == 0 or sv[2] < _PLANARITY_TOL * sv[0]:
        raise PoseError(
            "POSIT needs non-coplanar points (the object points are coplanar or collinear); "
            "use a planar solver (ippe, sqpnp) for a planar target"
        )
    return M, xy


def _axes_and_depth(I_vec: np.ndarray, J_vec: np.ndarray):
    """Unit axes i, j, k and depth Z0 from I, J; None when they are degenerate."""
    nI, nJ = np.linalg.norm(I_vec), np.linalg.norm(J_vec)
    if not (np.isfinite(nI) and np.isfinite(nJ)) or nI == 0 or nJ == 0:
        return None
    i, j = I_vec / nI, J_vec / nJ
    k = np.cross(i, j)
    nk = np.linalg.norm(k)
    if nk < 1e-12:
        return None
    return i, j, k / nk, 2.0 / (nI + nJ)
