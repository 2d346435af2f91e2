"""vessel.json <-> :class:`~vesselmotion.targets.Vessel`.

Every target is a named set of 3-D points in vessel axes (x forward, y to port, z up),
metres, about the centre of gravity (../shared/formats.md). Kinds:

- ``cuboid``: ``size`` [L, W, H] > 0, ``position`` (centre of the bottom face),
  ``rpy_deg`` (default [0, 0, 0]); ``points`` is authoritative when present and must then
  use the corner names (``"+x-y+z"``...), otherwise the 8 corners are generated.
- ``points``: at least 4 named points; optional ``mesh`` (path or URL); optional ``faces``
  (cycles of >= 3 point names: the mesh's topology, as the API stores it, so that a
  vessel kept in the database is measured by its edges without the mesh file); optional
  ``edges`` (pairs of point names: the straight edges to measure, e.g. a hull's sheer line
  on the camera's side; see :attr:`~vesselmotion.targets.Target.line_edges`).
- ``aruco``: ``dictionary`` (an OpenCV ``DICT_*`` name), ``id``, ``size`` (edge, metres),
  ``position``, ``rpy_deg``; corners ``"0".."3"`` are generated unless ``points`` is given.

Unknown top-level keys are kept in ``Vessel.extra`` and written back (files written by a
newer version survive a round trip). Unknown keys inside a target are ignored.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from ..errors import FormatError
from ..targets import CUBOID_CORNER_NAMES, Target, Vessel, aruco_corners, cuboid_corners
from .mesh import faces_as_point_names, read_mesh
from ._fields import (
    describe,
    expect_int,
    expect_mapping,
    expect_number,
    expect_string,
    expect_vector,
    join,
    load_json_file,
    require,
    write_json_file,
)

__all__ = ["read_vessel", "vessel_from_dict", "vessel_to_dict", "write_vessel_json"]

_KINDS = ("cuboid", "points", "aruco")
_KNOWN_TOP_LEVEL = ("name", "scale", "targets")
_ARUCO_CORNER_NAMES = ("0", "1", "2", "3")
_MIN_POINTS = 4


def read_vessel(path) -> Vessel:
    """Read and validate vessel.json.

    A ``points`` target's ``mesh`` given as a local path (relative to the vessel.json) that
    exists is read, and its faces become the target's ``faces`` (so its edges can be
    measured); a URL or a file not present here is kept as a reference only (the points are
    then followed by KLT).

    Raises
    ------
    FormatError
        Missing file, invalid JSON, or a malformed field (named, e.g. ``targets[1].size``),
        or a named mesh that cannot be read.
    """
    d, source = load_json_file(path)
    vessel = vessel_from_dict(d, source)
    base = Path(path).parent
    targets = tuple(_with_mesh_faces(t, base, source, i) for i, t in enumerate(vessel.targets))
    return replace(vessel, targets=targets)


def _with_mesh_faces(t: Target, base: Path, source: str, index: int) -> Target:
    if t.kind != "points" or not t.mesh or "://" in t.mesh or not (base / t.mesh).is_file():
        return t
    field = f"targets[{index}].mesh"
    try:
        V, faces = read_mesh(base / t.mesh)
        named = faces_as_point_names(V, faces, t.points_m, source=t.mesh)
    except FormatError as err:
        raise FormatError(source, field, f"a readable mesh whose vertices are the target's points: {err}") from err
    return replace(t, faces=named)


def vessel_from_dict(d, source: str = "<vessel>") -> Vessel:
    """Validate a parsed vessel.json object and build the :class:`Vessel`."""
    d = expect_mapping(d, source, "")
    name = expect_string(require(d, "name", source), source, "name")
    scale = expect_number(require(d, "scale", source, default=1), source, "scale", positive=True)
    raw_targets = require(d, "targets", source)
    if not isinstance(raw_targets, list) or not raw_targets:
        raise FormatError(source, "targets", f"expected a non-empty list of targets, got {describe(raw_targets)}")
    targets = []
    seen: set[str] = set()
    for i, raw in enumerate(raw_targets):
        target = _target_from_dict(raw, source, f"targets[{i}]")
        if target.name in seen:
            raise FormatError(source, f"targets[{i}].name", f"unique target names; {target.name!r} is used twice")
        seen.add(target.name)
        targets.append(target)
    extra = {k: v for k, v in d.items() if k not in _KNOWN_TOP_LEVEL}
    return Vessel(name=name, targets=tuple(targets), scale=scale, extra=extra)


def _target_from_dict(raw, source: str, field: str) -> Target:
    t = expect_mapping(raw, source, field)
    name = expect_string(require(t, "name", source, field), source, join(field, "name"))
    kind = require(t, "kind", source, field)
    if kind not in _KINDS:
        raise FormatError(source, join(field, "kind"), f"expected one of {', '.join(_KINDS)}, got {describe(kind)}")
    mesh = t.get("mesh")
    if mesh is not None:
        mesh = expect_string(mesh, source, join(field, "mesh"))
    build = {"cuboid": _cuboid, "points": _points_target, "aruco": _aruco}[kind]
    return build(t, name, mesh, source, field)


def _vec3(t, key: str, source: str, field: str, default=None, positive: bool = False) -> np.ndarray:
    """Three finite numbers at ``field.key`` (required unless a default is given)."""
    if default is None:
        value = require(t, key, source, field)
    else:
        value = require(t, key, source, field, default=default)
    v = expect_vector(value, source, join(field, key), 3)
    if positive and not np.all(v > 0):
        raise FormatError(source, join(field, key), f"expected 3 numbers > 0, got {v.tolist()}")
    return v


def _named_points(value, source: str, field: str, names: tuple[str, ...] | None) -> dict[str, np.ndarray]:
    """Named 3-vectors; with ``names``, exactly those names, else at least 4 points."""
    pts = expect_mapping(value, source, field)
    if names is not None:
        unknown = [str(k) for k in pts if k not in names]
        missing = [k for k in names if k not in pts]
        if unknown or missing:
            got = "; ".join(s for s in (unknown and f"unknown: {', '.join(unknown)}",
                                        missing and f"missing: {', '.join(missing)}") if s)
            raise FormatError(source, field, f"exactly the point names {', '.join(names)} ({got})")
    elif len(pts) < _MIN_POINTS:
        raise FormatError(source, field, f"expected at least {_MIN_POINTS} points, got {len(pts)}")
    return {str(k): expect_vector(v, source, join(field, k), 3) for k, v in pts.items()}


def _cuboid(t, name: str, mesh, source: str, field: str) -> Target:
    size = _vec3(t, "size", source, field, positive=True)
    position = _vec3(t, "position", source, field)
    rpy = _vec3(t, "rpy_deg", source, field, default=[0.0, 0.0, 0.0])
    if t.get("points") is not None:
        points = _named_points(t["points"], source, join(field, "points"), CUBOID_CORNER_NAMES)
    else:
        points = cuboid_corners(size, position, rpy)
    return Target(name=name, kind="cuboid", points_m=points, size_m=size, position_m=position,
                  rpy_deg=rpy, mesh=mesh)


def _points_target(t, name: str, mesh, source: str, field: str) -> Target:
    points = _named_points(require(t, "points", source, field), source, join(field, "points"), None)
    faces = None if t.get("faces") is None else _faces(t["faces"], points, source, join(field, "faces"))
    edges = None if t.get("edges") is None else _edges(t["edges"], points, source, join(field, "edges"))
    return Target(name=name, kind="points", points_m=points, mesh=mesh, faces=faces, line_edges=edges)


def _edges(value, points: dict, source: str, field: str) -> tuple[tuple[str, str], ...]:
    """``edges``: pairs of two different point names of the target, each edge once."""
    if not isinstance(value, list) or not value:
        raise FormatError(source, field, f"a non-empty list of edges (pairs of point names), got {describe(value)}")
    seen: set[frozenset] = set()
    for k, edge in enumerate(value):
        if (not isinstance(edge, list) or len(edge) != 2 or not all(isinstance(n, str) and n in points for n in edge)
                or edge[0] == edge[1]):
            raise FormatError(source, f"{field}[{k}]", f"2 different names of the target's points, got {describe(edge)}")
        if frozenset(edge) in seen:
            raise FormatError(source, f"{field}[{k}]", f"each edge once, got {edge} a second time")
        seen.add(frozenset(edge))
    return tuple((a, b) for a, b in value)


def _faces(value, points: dict, source: str, field: str) -> tuple[tuple[str, ...], ...]:
    """``faces``: cycles of >= 3 of the target's point names (what its mesh gives)."""
    if not isinstance(value, list) or not value:
        raise FormatError(source, field, f"a non-empty list of faces (lists of point names), got {describe(value)}")
    for k, face in enumerate(value):
        if (not isinstance(face, list) or len(face) < 3
                or not all(isinstance(n, str) and n in points for n in face)):
            raise FormatError(source, f"{field}[{k}]", f">= 3 names of the target's points, got {describe(face)}")
    return tuple(tuple(face) for face in value)


def _aruco(t, name: str, mesh, source: str, field: str) -> Target:
    dictionary = expect_string(require(t, "dictionary", source, field), source, join(field, "dictionary"))
    if not (dictionary.startswith("DICT_") and isinstance(getattr(cv2.aruco, dictionary, None), int)):
        raise FormatError(source, join(field, "dictionary"),
                          f"an OpenCV ArUco dictionary name such as DICT_6X6_250, got {dictionary!r}")
    marker_id = expect_int(require(t, "id", source, field), source, join(field, "id"), minimum=0)
    n_markers = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary)).bytesList.shape[0]
    if marker_id >= n_markers:
        raise FormatError(source, join(field, "id"),
                          f"an id below {n_markers} ({dictionary} has {n_markers} markers), got {marker_id}")
    size = expect_number(require(t, "size", source, field), source, join(field, "size"), positive=True)
    position = _vec3(t, "position", source, field)
    rpy = _vec3(t, "rpy_deg", source, field, default=[0.0, 0.0, 0.0])
    if t.get("points") is not None:
        points = _named_points(t["points"], source, join(field, "points"), _ARUCO_CORNER_NAMES)
    else:
        points = aruco_corners(size, position, rpy)
    return Target(name=name, kind="aruco", points_m=points, size_m=np.array([size, size, 0.0]),
                  position_m=position, rpy_deg=rpy, mesh=mesh, dictionary=dictionary, marker_id=marker_id)


def vessel_to_dict(v: Vessel) -> dict:
    """The vessel.json object of a vessel.

    Points are always written (they are authoritative), so the file says exactly what the
    measurement used; unknown top-level keys read earlier (``Vessel.extra``) come last.
    """
    out: dict = {"name": v.name, "scale": _num(v.scale), "targets": [_target_to_dict(t) for t in v.targets]}
    for k, val in v.extra.items():
        out.setdefault(k, val)
    return out


def _num(x) -> float | int:
    f = float(x)
    return int(f) if f.is_integer() and abs(f) < 2**53 else f


def _target_to_dict(t: Target) -> dict:
    d: dict = {"name": t.name, "kind": t.kind}
    if t.kind == "aruco":
        d.update(dictionary=t.dictionary, id=int(t.marker_id), size=float(t.size_m[0]))
    elif t.kind == "cuboid":
        d["size"] = [float(x) for x in t.size_m]
    if t.kind in ("cuboid", "aruco"):
        d["position"] = [float(x) for x in t.position_m]
        d["rpy_deg"] = [float(x) for x in t.rpy_deg]
    d["points"] = {k: [float(x) for x in p] for k, p in t.points_m.items()}
    if t.mesh is not None:
        d["mesh"] = t.mesh
    if t.kind == "points" and t.faces:
        d["faces"] = [list(f) for f in t.faces]
    if t.kind == "points" and t.line_edges:
        d["edges"] = [list(e) for e in t.line_edges]
    return d


def write_vessel_json(path, vessel: Vessel) -> None:
    """Write vessel.json (atomically)."""
    write_json_file(path, vessel_to_dict(vessel))
