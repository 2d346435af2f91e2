"""What of a cuboid target a camera sees from a given pose: faces, edges, corners.

A cuboid target stands on the deck, so its bottom face ("-z") is never visible. A face is
visible when its outward normal points towards the camera by more than ``min_cos`` (faces
seen edge-on give no usable corners: their edges crowd together).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..targets import CUBOID_EDGES, CUBOID_FACES, Target

__all__ = ["CuboidView", "cuboid_view"]


@dataclass(frozen=True)
class CuboidView:
    """The visible part of a cuboid.

    Attributes
    ----------
    faces : tuple of str
        Visible face names ("+x", "-y", "+z", ...).
    edges : tuple of (str, str)
        Visible edges (corner-name pairs), each belonging to at least one visible face.
    corners : tuple of str
        Visible corners.
    corner_edges : dict of str -> tuple of int
        For each visible corner, the indices into ``edges`` of its visible edges.
    """

    faces: tuple[str, ...]
    edges: tuple[tuple[str, str], ...]
    corners: tuple[str, ...]
    corner_edges: dict[str, tuple[int, ...]]


def cuboid_view(target: Target, R_cam_from_vessel, t_cam_from_vessel, min_cos: float = 0.12) -> CuboidView:
    """Visible faces, edges and corners of ``target`` under the pose (R, t).

    Parameters
    ----------
    target : Target
        A ``cuboid`` target (its 8 named corners in vessel axes).
    R_cam_from_vessel : ndarray (3, 3)
    t_cam_from_vessel : ndarray (3,), metres
    min_cos : float
        Cosine between the face normal and the direction to the camera below which a face
        counts as edge-on (hidden).
    """
    if target.kind != "cuboid":
        raise ValueError(f"target {target.name!r} is {target.kind!r}, not a cuboid")
    R = np.asarray(R_cam_from_vessel, dtype=float)
    t = np.asarray(t_cam_from_vessel, dtype=float)
    P = {k: R @ v + t for k, v in target.points_m.items()}
    faces = []
    for name, (_, corners) in CUBOID_FACES.items():
        if name == "-z":
            continue
        Q = np.array([P[c] for c in corners])
        u, v = Q[1] - Q[0], Q[2] - Q[1]
        n = np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])
        centre = Q.mean(axis=0)
        cos = -float(n @ centre) / float(np.sqrt((n @ n) * (centre @ centre)))
        if cos > min_cos:
            faces.append(name)
    edge_set: list[tuple[str, str]] = []
    for name in faces:
        c = CUBOID_FACES[name][1]
        for i in range(4):
            a, b = c[i], c[(i + 1) % 4]
            e = (a, b) if (a, b) in _EDGE_INDEX else (b, a)
            if e not in edge_set:
                edge_set.append(e)
    corners = sorted({c for e in edge_set for c in e})
    corner_edges = {c: tuple(i for i, e in enumerate(edge_set) if c in e) for c in corners}
    return CuboidView(tuple(faces), tuple(edge_set), tuple(corners), corner_edges)


_EDGE_INDEX = {e: i for i, e in enumerate(CUBOID_EDGES)}
