"""Vessels and the rigid targets on them (the domain behind vessel.json).

Every target is a named set of 3-D points in **vessel axes** (x forward, y to port, z up;
metres, origin at the centre of gravity). A ``cuboid`` target also knows its topology
(edges and faces), which the renderer and the edge-based corner refinement need.

Cuboid corners are named by the signs of their target-frame coordinates: ``"+x-y+z"`` is
x = +L/2, y = -W/2, z = H (the bottom face is at z = 0 of the target frame, centred on
``position``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product

import numpy as np

from .motion.rotations import matrix_from_rpy

__all__ = [
    "Target",
    "Vessel",
    "CUBOID_CORNER_NAMES",
    "CUBOID_EDGES",
    "CUBOID_FACES",
    "cuboid_corners",
    "aruco_corners",
]

TARGET_KINDS = ("cuboid", "points", "aruco")

#: The 8 corner names, in a fixed order (x slowest, then y, then z).
CUBOID_CORNER_NAMES: tuple[str, ...] = tuple(
    f"{sx}x{sy}y{sz}z" for sx, sy, sz in product("-+", "-+", "-+")
)


def _corner(sx: str, sy: str, sz: str) -> str:
    return f"{sx}x{sy}y{sz}z"


def _edges() -> tuple[tuple[str, str], ...]:
    out = []
    for name in CUBOID_CORNER_NAMES:
        signs = [name[0], name[2], name[4]]
        for axis in range(3):
            if signs[axis] == "-":
                other = list(signs)
                other[axis] = "+"
                out.append((name, _corner(*other)))
    return tuple(out)


#: The 12 edges as pairs of corner names.
CUBOID_EDGES: tuple[tuple[str, str], ...] = _edges()

#: The 6 faces: name -> (outward normal in the target frame, 4 corners counter-clockwise
#: seen from outside).
CUBOID_FACES: dict[str, tuple[tuple[int, int, int], tuple[str, str, str, str]]] = {
    "+x": ((1, 0, 0), ("+x-y-z", "+x+y-z", "+x+y+z", "+x-y+z")),
    "-x": ((-1, 0, 0), ("-x+y-z", "-x-y-z", "-x-y+z", "-x+y+z")),
    "+y": ((0, 1, 0), ("+x+y-z", "-x+y-z", "-x+y+z", "+x+y+z")),
    "-y": ((0, -1, 0), ("-x-y-z", "+x-y-z", "+x-y+z", "-x-y+z")),
    "+z": ((0, 0, 1), ("-x-y+z", "+x-y+z", "+x+y+z", "-x+y+z")),
    "-z": ((0, 0, -1), ("-x+y-z", "+x+y-z", "+x-y-z", "-x-y-z")),
}


def cuboid_corners(size_m, position_m, rpy_deg) -> dict[str, np.ndarray]:
    """The 8 corners of a cuboid target in vessel axes.

    Parameters
    ----------
    size_m : array-like, shape (3,)
        [length along target x, width along y, height along z], metres.
    position_m : array-like, shape (3,)
        Centre of the bottom face in vessel axes, metres.
    rpy_deg : array-like, shape (3,)
        Target orientation in vessel axes (roll, pitch, yaw; ZYX), degrees.
    """
    L, W, H = (float(v) for v in np.asarray(size_m, dtype=float).reshape(3))
    R = matrix_from_rpy(np.radians(np.asarray(rpy_deg, dtype=float).reshape(3)))
    p = np.asarray(position_m, dtype=float).reshape(3)
    out = {}
    for name in CUBOID_CORNER_NAMES:
        local = np.array(
            [
                L / 2 if name[0] == "+" else -L / 2,
                W / 2 if name[2] == "+" else -W / 2,
                H if name[4] == "+" else 0.0,
            ]
        )
        out[name] = R @ local + p
    return out


def aruco_corners(size_m: float, position_m, rpy_deg) -> dict[str, np.ndarray]:
    """The 4 corners ``"0".."3"`` of a square marker in vessel axes.

    OpenCV's marker order: top-left, top-right, bottom-right, bottom-left seen from the
    front, i.e. in the marker frame (x right, y up, z out of the marker) at
    (-s/2, +s/2), (+s/2, +s/2), (+s/2, -s/2), (-s/2, -s/2).
    """
    s = float(size_m) / 2
    R = matrix_from_rpy(np.radians(np.asarray(rpy_deg, dtype=float).reshape(3)))
    p = np.asarray(position_m, dtype=float).reshape(3)
    local = [(-s, s, 0.0), (s, s, 0.0), (s, -s, 0.0), (-s, -s, 0.0)]
    return {str(i): R @ np.array(c) + p for i, c in enumerate(local)}


@dataclass(frozen=True)
class Target:
    """One rigid target on the vessel.

    Attributes
    ----------
    name : str
    kind : str
        "cuboid", "points" or "aruco".
    points_m : dict of str -> ndarray (3,)
        Named points in vessel axes, metres (authoritative).
    size_m, position_m, rpy_deg : ndarray (3,) or None
        The cuboid's / marker's parameters (marker: ``size_m`` is [s, s, 0]).
    mesh : str or None
        Path or URL of an OBJ/PLY mesh in vessel axes.
    faces : tuple of tuple of str, or None
        Faces of a ``points`` target's surface as cycles of its point names (from its mesh,
        when the mesh could be read): with them its edges can be measured to sub-pixel like a
        cuboid's. None: no topology known (the points are followed by KLT).
    line_edges : tuple of (str, str), or None
        A ``points`` target's declared straight edges (vessel.json ``edges``): only these are
        measured, e.g. a hull's sheer line, the long deck edge on the camera's side. Without
        ``faces`` they are taken as seen whenever they are in front of the camera (declare
        only the edges the camera sees); with ``faces`` they are those of the visible faces'
        edges that are measured. An edge contributes its line to the model-based refinement
        (:mod:`~vesselmotion.vision.model_refine`); where two declared edges meet at a
        clear angle their corner is measured too.
    dictionary : str or None, marker_id : int or None
        ArUco dictionary name (e.g. "DICT_6X6_250") and marker id.
    """

    name: str
    kind: str
    points_m: dict[str, np.ndarray]
    size_m: np.ndarray | None = None
    position_m: np.ndarray | None = None
    rpy_deg: np.ndarray | None = None
    mesh: str | None = None
    dictionary: str | None = None
    marker_id: int | None = None
    faces: tuple[tuple[str, ...], ...] | None = None
    line_edges: tuple[tuple[str, str], ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in TARGET_KINDS:
            raise ValueError(f"target {self.name!r}: kind must be one of {TARGET_KINDS}, got {self.kind!r}")
        pts = {}
        for k, v in self.points_m.items():
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise ValueError(f"target {self.name!r}: point {k!r} must be 3 finite numbers, got {v!r}")
            pts[str(k)] = a
        if not pts:
            raise ValueError(f"target {self.name!r} has no points")
        object.__setattr__(self, "points_m", pts)
        if self.faces is not None:
            faces = tuple(tuple(str(n) for n in f) for f in self.faces)
            for f in faces:
                unknown = [n for n in f if n not in pts]
                if len(f) < 3 or unknown:
                    raise ValueError(f"target {self.name!r}: face {f} must name >= 3 of its points"
                                     + (f"; unknown {unknown}" if unknown else ""))
            object.__setattr__(self, "faces", faces)
        if self.line_edges is not None:
            if self.kind != "points":
                raise ValueError(f"target {self.name!r}: only a points target declares edges, this is a {self.kind}")
            edges = tuple((str(a), str(b)) for a, b in self.line_edges)
            seen: set[frozenset] = set()
            for a, b in edges:
                unknown = [n for n in (a, b) if n not in pts]
                if unknown or a == b or frozenset((a, b)) in seen:
                    raise ValueError(f"target {self.name!r}: edge ({a!r}, {b!r}) must join two different of its "
                                     f"points, once" + (f"; unknown {unknown}" if unknown else ""))
                seen.add(frozenset((a, b)))
            if not edges:
                raise ValueError(f"target {self.name!r}: declared edges must not be empty")
            object.__setattr__(self, "line_edges", edges)

    @property
    def point_names(self) -> tuple[str, ...]:
        return tuple(self.points_m)

    def points_array(self, names=None) -> np.ndarray:
        """Points (N, 3) in vessel axes, in the order of ``names`` (default: all)."""
        names = self.point_names if names is None else names
        return np.array([self.points_m[n] for n in names]).reshape(-1, 3)

    @property
    def edges(self) -> tuple[tuple[str, str], ...]:
        """Model edges as pairs of point names (cuboids: 12; aruco: 4; points: the declared
        ones, else from faces)."""
        if self.line_edges:
            return self.line_edges
        if self.kind == "cuboid":
            return CUBOID_EDGES
        if self.kind == "aruco":
            return (("0", "1"), ("1", "2"), ("2", "3"), ("3", "0"))
        if self.faces:
            out: list[tuple[str, str]] = []
            for f in self.faces:
                for a, b in zip(f, f[1:] + f[:1]):
                    if (a, b) not in out and (b, a) not in out:
                        out.append((a, b))
            return tuple(out)
        return ()


@dataclass(frozen=True)
class Vessel:
    """A vessel (or physical model) and its targets.

    ``scale`` is N of a 1:N model (1 = full size).
    """

    name: str
    targets: tuple[Target, ...]
    scale: float = 1.0
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", tuple(self.targets))
        if not self.targets:
            raise ValueError(f"vessel {self.name!r} has no targets")
        names = [t.name for t in self.targets]
        if len(set(names)) != len(names):
            raise ValueError(f"vessel {self.name!r}: target names must be unique, got {names}")
        if not (float(self.scale) > 0):
            raise ValueError(f"vessel {self.name!r}: scale must be > 0, got {self.scale}")

    def target(self, name: str) -> Target:
        for t in self.targets:
            if t.name == name:
                return t
        raise KeyError(f"vessel {self.name!r} has no target {name!r}; it has {[t.name for t in self.targets]}")
