"""Rotations in the project's one convention.

Convention (../shared/formats.md): Tait-Bryan angles **ZYX**,
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, active rotations of right-handed axes, angles in
radians inside the maths and degrees at every edge (files, API, UI). ``R`` maps vectors
expressed in the rotated (vessel) axes into the fixed (earth) axes.

Gimbal-lock policy: at ``|pitch| = 90 deg`` roll and yaw are not separable; there
``rpy_from_matrix`` returns ``roll = 0`` and puts the whole remaining rotation into yaw, so
that ``matrix_from_rpy(rpy_from_matrix(R))`` still equals ``R``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "matrix_from_rpy",
    "rpy_from_matrix",
    "matrix_from_rotvec",
    "rotvec_from_matrix",
    "rotation_angle",
    "nearest_rotation",
    "mean_rotation",
]

_GIMBAL_EPS = 1e-9


def matrix_from_rpy(rpy_rad) -> np.ndarray:
    """Rotation matrix from roll, pitch, yaw.

    Parameters
    ----------
    rpy_rad : array-like, shape (3,) or (N, 3)
        (roll, pitch, yaw) in radians.

    Returns
    -------
    R : ndarray, shape (3, 3) or (N, 3, 3)
        ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
    """
    a = np.asarray(rpy_rad, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"rpy_rad must have shape (3,) or (N, 3), got {a.shape}")
    r, p, y = a[..., 0], a[..., 1], a[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.empty(a.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def rpy_from_matrix(R) -> np.ndarray:
    """Roll, pitch, yaw (radians) of a rotation matrix; inverse of :func:`matrix_from_rpy`.

    Parameters
    ----------
    R : array-like, shape (3, 3) or (N, 3, 3)
        Proper rotation matrices.

    Returns
    -------
    rpy_rad : ndarray, shape (3,) or (N, 3)
        roll in (-pi, pi], pitch in [-pi/2, pi/2], yaw in (-pi, pi]. At gimbal lock
        (``|pitch| = pi/2``) roll is 0 (see the module docstring).
    """
    M = np.asarray(R, dtype=float)
    if M.shape[-2:] != (3, 3):
        raise ValueError(f"R must have shape (3, 3) or (N, 3, 3), got {M.shape}")
    sp = np.clip(-M[..., 2, 0], -1.0, 1.0)
    cp_sq = M[..., 0, 0] ** 2 + M[..., 1, 0] ** 2
    # atan2 rather than arcsin: accurate to rounding even next to gimbal lock.
    pitch = np.arctan2(-M[..., 2, 0], np.sqrt(cp_sq))
    locked = cp_sq < _GIMBAL_EPS**2
    roll = np.where(locked, 0.0, np.arctan2(M[..., 2, 1], M[..., 2, 2]))
    yaw_free = np.arctan2(M[..., 1, 0], M[..., 0, 0])
    # At pitch = +90 deg: R[0,1] = -sin(yaw - roll), R[1,1] = cos(yaw - roll); at -90 deg
    # R[0,1] = -sin(yaw + roll). With roll = 0 both give yaw = atan2(-R[0,1], R[1,1]).
    yaw_locked = np.arctan2(-M[..., 0, 1], M[..., 1, 1])
    yaw = np.where(locked, yaw_locked, yaw_free)
    pitch = np.where(locked, np.sign(sp) * np.pi / 2, pitch)
    return np.stack([roll, pitch, yaw], axis=-1)


def matrix_from_rotvec(rotvec) -> np.ndarray:
    """Rotation matrix (3, 3) from an axis-angle vector (3,) in radians (Rodrigues)."""
    v = np.asarray(rotvec, dtype=float).reshape(3)
    theta = float(np.linalg.norm(v))
    if theta < 1e-15:
        return np.eye(3)
    k = v / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * (K @ K)


def rotvec_from_matrix(R) -> np.ndarray:
    """Axis-angle vector (3,) in radians from a rotation matrix (3, 3)."""
    M = np.asarray(R, dtype=float).reshape(3, 3)
    cos_t = np.clip((np.trace(M) - 1) / 2, -1.0, 1.0)
    theta = float(np.arccos(cos_t))
    if theta < 1e-12:
        return np.zeros(3)
    if np.pi - theta < 1e-6:
        # Near 180 deg the antisymmetric part vanishes: take the axis from R + I.
        B = (M + np.eye(3)) / 2
        k = np.sqrt(np.clip(np.diag(B), 0, None))
        i = int(np.argmax(k))
        k = B[i] / k[i]
        return theta * k / np.linalg.norm(k)
    w = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    return theta * w / (2 * np.sin(theta))


def rotation_angle(R_a, R_b) -> float:
    """Angle (radians) of the rotation that takes ``R_a`` to ``R_b`` (geodesic distance)."""
    M = np.asarray(R_a, dtype=float).T @ np.asarray(R_b, dtype=float)
    return float(np.arccos(np.clip((np.trace(M) - 1) / 2, -1.0, 1.0)))


def nearest_rotation(M) -> np.ndarray:
    """The rotation matrix (3, 3) closest to ``M`` (3, 3) in the Frobenius norm.

    Projection onto SO(3) by SVD, ``U diag(1, 1, det(U V^T)) V^T``; the sign fix keeps the
    result a proper rotation (det = +1) even when ``M`` is near a reflection.
    """
    A = np.asarray(M, dtype=float).reshape(3, 3)
    U, _, Vt = np.linalg.svd(A)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U @ Vt))) or 1.0])
    return U @ D @ Vt


def mean_rotation(R) -> np.ndarray:
    """Chordal L2 mean (3, 3) of rotations ``R`` (N, 3, 3), N >= 1.

    Minimises the sum of squared Frobenius distances to the inputs: the arithmetic mean
    of the matrices projected onto SO(3) (:func:`nearest_rotation`). It is left- and
    right-invariant (``mean(A R_i B) = A mean(R_i) B``) and equals the usual quaternion
    average (Markley et al., 2007).
    """
    Rs = np.asarray(R, dtype=float)
    if Rs.ndim != 3 or Rs.shape[1:] != (3, 3) or Rs.shape[0] == 0:
        raise ValueError(f"R must have shape (N, 3, 3) with N >= 1, got {Rs.shape}")
    return nearest_rotation(Rs.mean(axis=0))
