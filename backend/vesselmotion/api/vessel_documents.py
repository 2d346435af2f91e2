"""vessel.json documents and their target meshes, as the vessels endpoints store them.

A ``points`` target of vessel.json may name a mesh file (OBJ or ASCII PLY in vessel axes).
Uploaded with the vessel (or later, per target), the mesh is checked against the target's
points and its faces are written into the stored document as the target's ``faces``
(cycles of point names): a vessel kept in the database, and every job's snapshot of it,
then carries the topology its edges are measured with. The file itself is kept under
``<data_dir>/vessels/<vessel id>/target-<target id>.<obj|ply>`` for download.
"""

from __future__ import annotations

import copy
import json
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from fastapi import HTTPException

from ..errors import FormatError
from ..formats.mesh import faces_as_point_names, read_mesh
from ..formats.vessel import vessel_from_dict
from ..targets import Target, Vessel

__all__ = ["MESH_SUFFIXES", "MAX_MESH_BYTES", "MAX_DOCUMENT_BYTES", "PreparedVessel",
           "parse_document", "prepare_vessel", "mesh_faces", "vessel_folder", "mesh_file",
           "store_mesh", "with_faces", "local_mesh_name", "remove_folder", "parse_vessel"]

MESH_SUFFIXES = (".obj", ".ply")
#: Largest mesh file accepted.
MAX_MESH_BYTES = 20_000_000
#: Largest vessel.json accepted.
MAX_DOCUMENT_BYTES = 2_000_000


@dataclass
class PreparedVessel:
    """A checked vessel: the document to store (faces filled in), the parsed vessel, the
    meshes to keep ({target name: (bytes, suffix)}) and warnings for the answer."""

    document: dict[str, Any]
    vessel: Vessel
    meshes: dict[str, tuple[bytes, str]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def parse_document(raw: bytes, source: str = "vessel.json") -> dict[str, Any]:
    """The JSON object of an uploaded vessel.json (422 when it is not one)."""
    try:
        doc = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise HTTPException(422, f"{source}: UTF-8 text, got undecodable bytes at offset "
                                 f"{err.start}") from None
    except json.JSONDecodeError as err:
        raise HTTPException(422, f"{source}: line {err.lineno} column {err.colno}: valid JSON "
                                 f"({err.msg})") from None
    if not isinstance(doc, dict):
        raise HTTPException(422, f"{source}: a JSON object (a vessel.json document)")
    return doc


def parse_vessel(doc: dict[str, Any], source: str = "vessel.json") -> Vessel:
    """The vessel of a document (422 naming the field when malformed)."""
    try:
        return vessel_from_dict(doc, source)
    except FormatError as err:
        raise HTTPException(422, str(err)) from None


def local_mesh_name(target: Target) -> str | None:
    """The file name a target's ``mesh`` refers to (None for no mesh, a URL or another kind)."""
    if target.kind != "points" or not target.mesh or "://" in target.mesh:
        return None
    return PurePosixPath(target.mesh.replace("\\", "/")).name


def mesh_faces(data: bytes, suffix: str, target: Target, where: str, folder: Path
               ) -> tuple[list[list[str]], int]:
    """The faces of a mesh file as lists of the target's point names, and how many faces
    the mesh has (those with a vertex that is not one of the points are left out); 422
    when the mesh is unreadable or no face is made of the points."""
    if suffix not in MESH_SUFFIXES:
        raise HTTPException(415, f"{where}: a mesh is an .obj or ASCII .ply file")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{uuid.uuid4().hex}{suffix}"
    path.write_bytes(data)
    try:
        vertices, faces = read_mesh(path)
        named = faces_as_point_names(vertices, faces, target.points_m, source=where)
    except FormatError as err:
        raise HTTPException(422, f"{where}: a readable mesh whose vertices are target "
                                 f"{target.name!r}'s points: {err.expected}") from None
    finally:
        path.unlink(missing_ok=True)
    return [list(f) for f in named], len(faces)


def with_faces(document: dict[str, Any], target_name: str, faces: list[list[str]],
               mesh_name: str | None = None) -> dict[str, Any]:
    """A copy of ``document`` whose target ``target_name`` has these faces (and mesh name)."""
    doc = copy.deepcopy(document)
    for entry in doc.get("targets", []):
        if isinstance(entry, dict) and entry.get("name") == target_name:
            entry["faces"] = faces
            if mesh_name and not entry.get("mesh"):
                entry["mesh"] = mesh_name
    return doc


def prepare_vessel(doc: dict[str, Any], meshes: dict[str, bytes], scratch: Path) -> PreparedVessel:
    """Check a vessel.json and the mesh files uploaded with it (by file name).

    A mesh the document names but that was not sent leaves its target to KLT (a warning
    says so); a mesh sent that no target names is refused (422).
    """
    vessel = parse_vessel(doc)
    prepared = PreparedVessel(copy.deepcopy(doc), vessel)
    used = set()
    for i, target in enumerate(vessel.targets):
        name = local_mesh_name(target)
        if name is None:
            continue
        if name not in meshes:
            prepared.warnings.append(
                f"targets[{i}].mesh names {name!r}, which was not uploaded: target "
                f"{target.name!r} is tracked by KLT until the mesh is sent "
                "(PUT /api/v1/vessels/{id}/targets/{target id}/mesh)")
            continue
        suffix = PurePosixPath(name).suffix.lower()
        faces, n_mesh = mesh_faces(meshes[name], suffix, target, f"targets[{i}].mesh ({name})",
                                   scratch)
        if len(faces) < n_mesh:
            prepared.warnings.append(
                f"targets[{i}].mesh ({name}): {n_mesh - len(faces)} of its {n_mesh} faces have a "
                f"vertex that is not one of target {target.name!r}'s points; they were left out")
        prepared.document = with_faces(prepared.document, target.name, faces)
        prepared.meshes[target.name] = (meshes[name], suffix)
        used.add(name)
    unused = sorted(set(meshes) - used)
    if unused:
        raise HTTPException(422, f"mesh file(s) {unused} are named by no points target's "
                                 "'mesh' in vessel.json")
    prepared.vessel = parse_vessel(prepared.document)
    return prepared


def vessel_folder(data_dir: Path, vessel_id: int) -> Path:
    """Where a vessel's mesh files are kept."""
    return Path(data_dir) / "vessels" / str(int(vessel_id))


def mesh_file(data_dir: Path, vessel_id: int, target_id: int) -> Path | None:
    """The stored mesh of a target, or None."""
    for suffix in MESH_SUFFIXES:
        path = vessel_folder(data_dir, vessel_id) / f"target-{int(target_id)}{suffix}"
        if path.is_file():
            return path
    return None


def store_mesh(data_dir: Path, vessel_id: int, target_id: int, data: bytes, suffix: str) -> Path:
    """Write a target's mesh (replacing one of the other suffix)."""
    folder = vessel_folder(data_dir, vessel_id)
    folder.mkdir(parents=True, exist_ok=True)
    old = mesh_file(data_dir, vessel_id, target_id)
    path = folder / f"target-{int(target_id)}{suffix}"
    tmp = folder / f".{uuid.uuid4().hex}{suffix}"
    tmp.write_bytes(data)
    tmp.replace(path)
    if old is not None and old != path:
        old.unlink(missing_ok=True)
    return path


def remove_folder(data_dir: Path, vessel_id: int) -> None:
    """Delete a vessel's mesh files."""
    shutil.rmtree(vessel_folder(data_dir, vessel_id), ignore_errors=True)
