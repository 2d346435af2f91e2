"""What of a rigid polyhedral target a camera sees from a given pose: faces, edges, corners.

Works for cuboids (their 6 faces) and for ``points`` targets whose faces are known from a
mesh (a convex superstructure block). A target stands on the deck, so a face whose outward
normal points straight down (a cuboid's bottom "-z", a block's floor) is never visible. A
face is visible when its outward normal points towards the camera by more than ``min_cos``
(faces seen edge-on give no usable corners: their edges crowd together). A face turned
towards the camera by less than that is still in the image, as a sliver a few pixels wide
along the visible faces' edges: its edges are returned as ``crowding``, for the edge
measurement to fit beside (or keep clear of). Occlusion by other objects is not modelled; the targets are
assumed convex.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from ..targets import CUBOID_FACES, Target

__all__ = ["CuboidView", "cuboid_view", "target_view", "ViewPlanner", "surface_faces"]


@dataclass(frozen=True)
class CuboidView:
    """The visible part of a polyhedral target.

    Attributes
    ----------
    faces : tuple of str
        Names of the visible faces: a cuboid's "+x", "-y", "+z"...; "face<i>" (the i-th of
        :func:`surface_faces`) for a mesh target.
    edges : tuple of (str, str)
        Visible edges (point-name pairs), each belonging to at least one visible face.
    corners : tuple of str
        Visible corners.
    corner_edges : dict of str -> tuple of int
        For each visible corner, the indices into ``edges`` of its visible edges.
    crowding : tuple of (str, str)
        Edges of the faces seen nearly edge-on (turned towards the camera, but by no more
        than ``min_cos``) that are not among ``edges``: image edges a few pixels from the
        visible ones, which a measurement of those must not take for them.
    """

    faces: tuple[str, ...]
    edges: tuple[tuple[str, str], ...]
    corners: tuple[str, ...]
    corner_edges: dict[str, tuple[int, ...]]
    crowding: tuple[tuple[str, str], ...] = ()


def surface_faces(target: Target) -> tuple[tuple[str, ...], ...]:
    """The faces that can ever be seen, as point-name cycles oriented outwards.

    Cuboids: the 5 faces other than the bottom. ArUco markers: their front (the black
    square, whose outer edges are measured). Mesh targets: their faces less the
    downward-facing ones.
    """
    if target.kind == "cuboid":
        return tuple(c for name, (_, c) in CUBOID_FACES.items() if name != "-z")
    if target.kind == "aruco":
        # Corners 0..3 run clockwise seen from the front (OpenCV's order): reversed, the
        # cycle is counter-clockwise seen from outside, i.e. its normal is the marker's +z.
        return (("0", "3", "2", "1"),)
    if not target.faces:
        return ()
    P = target.points_m
    centre = np.mean([P[n] for f in target.faces for n in f], axis=0)
    out = []
    for f in target.faces:
        Q = np.array([P[n] for n in f])
        n = _newell(Q)
        if n @ (Q.mean(axis=0) - centre) < 0:
            f, n = tuple(reversed(f)), -n
        if n[2] > -0.99:
            out.append(tuple(f))
    return tuple(out)


def _newell(Q: np.ndarray) -> np.ndarray:
    n = np.zeros(3)
    for a, b in zip(Q, np.roll(Q, -1, axis=0)):
        n += [(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]), (a[0] - b[0]) * (a[1] + b[1])]
    return n / np.linalg.norm(n)


def target_view(target: Target, R_cam_from_vessel, t_cam_from_vessel, min_cos: float = 0.12,
                faces: tuple[tuple[str, ...], ...] | None = None) -> CuboidView:
    """Visible faces, edges and corners of ``target`` under the pose (R, t), metres.

    ``faces``: :func:`surface_faces` of the target, when the caller keeps them. A caller
    that asks for every frame keeps a :class:`ViewPlanner` instead.
    """
    return ViewPlanner(target, faces).view(R_cam_from_vessel, t_cam_from_vessel, min_cos)


class ViewPlanner:
    """:func:`target_view` of one target, frame after frame.

    The faces' normals and centres are kept in vessel axes (a pose only rotates them), so a
    frame's visibility test is two small matrix products; the view (edges, corners,
    crowding) of each set of visible and sliver faces is built once and re-used, as the
    same faces stay in view for many frames. Views are shared: do not modify them.
    """

    #: Distinct views kept (a recording shows a handful; the bound only caps the memory).
    MAX_VIEWS = 256

    def __init__(self, target: Target, faces: tuple[tuple[str, ...], ...] | None = None) -> None:
        self.target = target
        self.faces = surface_faces(target) if faces is None else faces
        P = target.points_m
        Q = [np.array([P[c] for c in f], dtype=float) for f in self.faces]
        # A face's normal from its first three corners, as seen (outward for the cycles of
        # surface_faces); its centre is the mean of its corners.
        self._normal = np.array([np.cross(q[1] - q[0], q[2] - q[1]) for q in Q]).reshape(-1, 3)
        self._centre = np.array([q.mean(axis=0) for q in Q]).reshape(-1, 3)
        self._views: dict[tuple, CuboidView] = {}

    def view(self, R_cam_from_vessel, t_cam_from_vessel, min_cos: float = 0.12) -> CuboidView:
        R = np.asarray(R_cam_from_vessel, dtype=float)
        t = np.asarray(t_cam_from_vessel, dtype=float)
        target = self.target
        if target.line_edges and not self.faces:
            # Declared edges without a surface: seen whenever both ends are in front of the camera.
            P = target.points_m
            front = [(a, b) for a, b in target.line_edges if (R @ P[a] + t)[2] > 0 and (R @ P[b] + t)[2] > 0]
            return _view((), front)
        n = self._normal @ R.T
        c = self._centre @ R.T + t
        cos = -np.einsum("ij,ij->i", n, c) / np.sqrt(np.einsum("ij,ij->i", n, n) * np.einsum("ij,ij->i", c, c))
        visible = tuple(int(i) for i in np.flatnonzero(cos > min_cos))
        slivers = tuple(int(i) for i in np.flatnonzero((cos > 0) & ~(cos > min_cos)))
        key = (visible, slivers)
        out = self._views.get(key)
        if out is None:
            if len(self._views) >= self.MAX_VIEWS:
                self._views.clear()
            out = self._views[key] = self._build(visible, slivers)
        return out

    def silhouette_faces(self, R_cam_from_vessel, t_cam_from_vessel, edges) -> list[tuple[str, ...] | None]:
        """Per edge (point-name pair), the one face turned towards the camera that it borders,
        as a point-name cycle, when it is a silhouette (the background lies beyond it); None
        when two faces turned towards the camera share it (the target on both sides), or
        none does (declared edges without a surface)."""
        if not self.faces:
            return [None] * len(edges)
        R = np.asarray(R_cam_from_vessel, dtype=float)
        t = np.asarray(t_cam_from_vessel, dtype=float)
        n = self._normal @ R.T
        c = self._centre @ R.T + t
        front = np.einsum("ij,ij->i", n, c) < 0
        out: list[tuple[str, ...] | None] = []
        for a, b in edges:
            key = frozenset((a, b))
            faces = [f for i, f in enumerate(self.faces)
                     if front[i] and any(frozenset(p) == key for p in zip(f, f[1:] + f[:1]))]
            out.append(faces[0] if len(faces) == 1 else None)
        return out

    def _build(self, visible: tuple[int, ...], slivers: tuple[int, ...]) -> CuboidView:
        target, faces = self.target, self.faces
        edge_set = _face_edges(faces, visible)
        if target.line_edges:
            declared = {frozenset(e) for e in target.line_edges}
            edge_set = [e for e in edge_set if frozenset(e) in declared]
        measured = set(edge_set)
        crowding = [e for e in _face_edges(faces, slivers) if e not in measured]
        names = _CUBOID_FACE_NAMES if target.kind == "cuboid" else tuple(f"face{i}" for i in range(len(faces)))
        return _view(tuple(names[i] for i in visible), edge_set, tuple(crowding))


def _face_edges(faces, chosen) -> list[tuple[str, str]]:
    """The edges (sorted name pairs, each once, in face order) of the faces ``chosen``."""
    out: list[tuple[str, str]] = []
    seen: set[frozenset] = set()
    for i in chosen:
        f = faces[i]
        for a, b in zip(f, f[1:] + f[:1]):
            key = frozenset((a, b))
            if key not in seen:
                seen.add(key)
                out.append((a, b) if a < b else (b, a))
    return out


def _view(face_names: tuple[str, ...], edge_set, crowding: tuple = ()) -> CuboidView:
    corners = sorted({c for e in edge_set for c in e})
    corner_edges = {c: tuple(i for i, e in enumerate(edge_set) if c in e) for c in corners}
    return CuboidView(face_names, tuple(edge_set), tuple(corners), corner_edges, crowding)


_CUBOID_FACE_NAMES = tuple(name for name in CUBOID_FACES if name != "-z")


def cuboid_view(target: Target, R_cam_from_vessel, t_cam_from_vessel, min_cos: float = 0.12) -> CuboidView:
    """:func:`target_view` for a ``cuboid`` target (refuses other kinds)."""
    if target.kind != "cuboid":
        raise ValueError(f"target {target.name!r} is {target.kind!r}, not a cuboid")
    return target_view(target, R_cam_from_vessel, t_cam_from_vessel, min_cos)
