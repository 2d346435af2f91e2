"""Homogeneous rigid transforms, named ``T_<to>_from_<from>`` (4x4, metres)."""

from __future__ import annotations

import numpy as np

__all__ = ["transform_from", "invert_transform", "apply_transform"]


def transform_from(R, t) -> np.ndarray:
    """4x4 transform from a rotation (3, 3) and a translation (3,) in metres."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float).reshape(3, 3)
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


def invert_transform(T) -> np.ndarray:
    """Inverse of a rigid 4x4 transform (uses R^T, exact for rotations)."""
    T = np.asarray(T, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def apply_transform(T, points) -> np.ndarray:
    """Map points (N, 3) through a 4x4 transform; returns (N, 3)."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    T = np.asarray(T, dtype=float)
    return P @ T[:3, :3].T + T[:3, 3]
