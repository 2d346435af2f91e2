"""Target meshes (OBJ, ASCII PLY) in vessel axes, and their faces as cycles of point names.

A ``points`` target may name a mesh of the superstructure it stands for (formats.md). The
mesh's vertices that coincide with the target's named points (within ``tol_m``) give the
faces' topology, so that the visible edges can be measured to sub-pixel like a cuboid's.
Only the faces all of whose vertices are named points are kept.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FormatError

__all__ = ["read_mesh", "write_obj", "faces_as_point_names"]


def read_mesh(path) -> tuple[np.ndarray, tuple[tuple[int, ...], ...]]:
    """Vertices (V, 3) in metres and faces (vertex-index cycles) of an OBJ or ASCII PLY file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError as err:
        raise FormatError(str(p), "", "mesh file not found") from err
    except (OSError, UnicodeDecodeError) as err:
        raise FormatError(str(p), "", f"a text OBJ or ASCII PLY mesh ({err})") from err
    if text.startswith("ply"):
        return _read_ply(text, str(p))
    return _read_obj(text, str(p))


def _read_obj(text: str, source: str):
    verts, faces = [], []
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        try:
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                # "f 1 2 3", "f 1/1 2/2 3/3", "f 1//1 ..."; negative indices count from the end.
                idx = [int(tok.split("/")[0]) for tok in parts[1:]]
                faces.append(tuple(i - 1 if i > 0 else len(verts) + i for i in idx))
        except ValueError as err:
            raise FormatError(source, f"line {lineno}", f"numbers in an OBJ 'v' or 'f' line ({err})") from err
    return _checked(np.array(verts, dtype=float).reshape(-1, 3), faces, source)


def _read_ply(text: str, source: str):
    lines = text.splitlines()
    try:
        end = lines.index("end_header")
    except ValueError as err:
        raise FormatError(source, "header", "a PLY header ending with 'end_header'") from err
    header = [ln.split() for ln in lines[:end]]
    if ["format", "ascii", "1.0"] not in header:
        raise FormatError(source, "format", "ASCII PLY ('format ascii 1.0'); convert binary PLY to OBJ or ASCII")
    counts = {h[1]: int(h[2]) for h in header if h and h[0] == "element"}
    nv, nf = counts.get("vertex", 0), counts.get("face", 0)
    body = lines[end + 1:]
    try:
        verts = [[float(x) for x in body[i].split()[:3]] for i in range(nv)]
        faces = []
        for i in range(nv, nv + nf):
            tok = [int(x) for x in body[i].split()]
            faces.append(tuple(tok[1:1 + tok[0]]))
    except (ValueError, IndexError) as err:
        raise FormatError(source, "body", f"{nv} vertex lines then {nf} face lines ({err})") from err
    return _checked(np.array(verts, dtype=float).reshape(-1, 3), faces, source)


def _checked(V: np.ndarray, faces, source: str):
    if V.shape[0] < 4 or not faces:
        raise FormatError(source, "", f"a mesh with >= 4 vertices and >= 1 face, got {V.shape[0]} and {len(faces)}")
    for k, f in enumerate(faces):
        if len(f) < 3 or min(f) < 0 or max(f) >= V.shape[0]:
            raise FormatError(source, f"face {k + 1}", f">= 3 vertex indices within 1..{V.shape[0]}")
    if not np.all(np.isfinite(V)):
        raise FormatError(source, "vertices", "finite coordinates")
    return V, tuple(faces)


def write_obj(path, vertices_m, faces) -> None:
    """Write an OBJ mesh (vertices in metres, faces as 0-based index cycles)."""
    lines = ["# VesselMotion target mesh, vessel axes (x forward, y port, z up), metres"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(vertices_m, dtype=float)]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def faces_as_point_names(vertices_m, faces, points_m: dict, tol_m: float = 1e-3,
                         source: str = "<mesh>") -> tuple[tuple[str, ...], ...]:
    """Faces as cycles of point names: each mesh vertex matched to the nearest named point.

    Faces with a vertex that is not a named point (farther than ``tol_m``) are dropped; a
    mesh none of whose faces is fully named is an error (it does not describe the points).
    """
    names = list(points_m)
    P = np.array([points_m[n] for n in names])
    V = np.asarray(vertices_m, dtype=float)
    d = np.linalg.norm(V[:, None, :] - P[None, :, :], axis=2)
    nearest = d.argmin(axis=1)
    named = d[np.arange(len(V)), nearest] <= tol_m
    out = tuple(tuple(names[nearest[i]] for i in f) for f in faces if all(named[i] for i in f))
    if not out:
        raise FormatError(source, "", f"a mesh whose faces' vertices are the target's points (within {tol_m * 1000:g} mm)")
    return out
