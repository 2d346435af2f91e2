"""Bodies of ``/api/v1/vessels`` and their targets."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict

from ...db.models import Target, Vessel

__all__ = ["VesselOut", "TargetOut", "VesselSort", "vessel_out", "target_out",
           "VESSEL_JSON_EXAMPLE"]

VesselSort = Literal["name", "-name", "id", "-id", "scale", "-scale", "created_at",
                     "-created_at"]

VESSEL_JSON_EXAMPLE = {
    "name": "MV Example (1:100 model)", "scale": 100,
    "targets": [
        {"name": "cube_fwd", "kind": "cuboid", "size": [0.08, 0.08, 0.08],
         "position": [0.55, 0.0, 0.10], "rpy_deg": [0, 0, 0]},
        {"name": "bridge", "kind": "points", "mesh": "bridge.obj",
         "points": {"a": [-0.85, 0.19, 0.26], "b": [-0.85, -0.19, 0.26],
                    "c": [-0.95, -0.19, 0.26], "d": [-0.95, 0.19, 0.26]}}]}


class TargetOut(BaseModel):
    """A target: its points (vessel axes, m) and how it is measured: "edges" (a cuboid, an
    ArUco marker, or a points target whose mesh faces are known) or "klt" (template tracking
    of its points).
    ``mesh`` is the file the vessel.json names; ``mesh_stored`` whether the server has it."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": 5, "name": "bridge", "kind": "points", "n_points": 4,
         "points": VESSEL_JSON_EXAMPLE["targets"][1]["points"], "mesh": "bridge.obj",
         "mesh_stored": True, "n_faces": 1, "measured_by": "edges"}]})
    id: int
    name: str
    kind: str
    n_points: int
    points: dict[str, list[float]]
    mesh: str | None
    mesh_stored: bool
    n_faces: int
    measured_by: Literal["edges", "klt"]


class VesselOut(BaseModel):
    """A vessel: ``scale`` N of a 1:N model (1 = full size), its targets and the vessel.json
    document the measurements use (with ``faces`` filled in from uploaded meshes)."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": 2, "name": "MV Example (1:100 model)", "scale": 100.0,
         "created_at": "2025-06-01T12:00:00Z", "targets": [], "warnings": [],
         "document": VESSEL_JSON_EXAMPLE}]})
    id: int
    name: str
    scale: float
    created_at: datetime
    targets: list[TargetOut]
    document: dict[str, Any]
    warnings: list[str] = []


def _doc_target(doc: dict[str, Any], name: str) -> dict[str, Any]:
    for t in doc.get("targets", []):
        if isinstance(t, dict) and t.get("name") == name:
            return t
    return {}


def target_out(target: Target, doc: dict[str, Any], mesh_stored: bool) -> TargetOut:
    """The body of a target row (``doc``: its vessel's document)."""
    entry = _doc_target(doc, target.name)
    faces = entry.get("faces") or []
    # As the tracker decides: cuboids, ArUco squares, meshed points and points with declared
    # edges by their edges.
    edges = target.kind in ("cuboid", "aruco") or (target.kind == "points" and bool(faces or entry.get("edges")))
    return TargetOut(id=target.id, name=target.name, kind=target.kind,
                     n_points=len(target.points), points=target.points,
                     mesh=entry.get("mesh"), mesh_stored=mesh_stored, n_faces=len(faces),
                     measured_by="edges" if edges else "klt")


def vessel_out(vessel: Vessel, stored_meshes: set[int], warnings: list[str] | None = None
               ) -> VesselOut:
    """The body of a vessel row (targets loaded); ``stored_meshes``: ids of targets with a
    mesh file on the server."""
    return VesselOut(id=vessel.id, name=vessel.name, scale=vessel.scale,
                     created_at=vessel.created_at, document=vessel.vessel_json,
                     targets=[target_out(t, vessel.vessel_json, t.id in stored_meshes)
                              for t in vessel.targets], warnings=warnings or [])
