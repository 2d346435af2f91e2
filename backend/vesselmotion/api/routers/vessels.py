"""Vessels and their targets: ``/api/v1/vessels`` (viewers read, admins write).

``POST /vessels`` takes a vessel.json document (formats.md), as ``application/json`` or as
the ``file`` part of a multipart form whose other ``mesh`` parts are the OBJ/PLY files its
``points`` targets name (matched by file name). Each mesh is checked against its target's
points and its faces are kept in the stored document, so the service measures that target
by its edges (like a cuboid) rather than by KLT; a mesh can also be sent later with
``PUT /vessels/{id}/targets/{target_id}/mesh``. A vessel's name is unique (409); one that
sources measure cannot be deleted (409).
"""

from __future__ import annotations

from pathlib import PurePosixPath

from fastapi import APIRouter, HTTPException, Request, Response
from fastapi.responses import FileResponse
from python_multipart.multipart import parse_options_header
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from ...db.models import Vessel
from ...db.repositories import vessels as repo
from ...db.session import session_scope
from .. import vessel_documents as docs
from ..access import AdminDep, ViewerDep
from ..deps import SessionDep
from ..schemas.common import API_PREFIX, Id, Limit, Offset, Page, split_sort
from ..schemas.vessels import (VESSEL_JSON_EXAMPLE, TargetOut, VesselOut, VesselSort,
                               target_out, vessel_out)
from ..uploads import ReceivedUpload, receive_upload

__all__ = ["router"]

router = APIRouter(prefix=f"{API_PREFIX}/vessels", tags=["vessels"])

_MAX_MESHES = 50
_NOT_FOUND = {404: {"description": "No such vessel or target"}}
_CREATE_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"type": "object", "description": "vessel.json"},
                         "example": VESSEL_JSON_EXAMPLE},
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary", "description": "vessel.json"},
        "mesh": {"type": "array", "items": {"type": "string", "format": "binary"},
                 "description": "OBJ/PLY files named by the targets' 'mesh'"}}}}}}}
_MESH_BODY = {"requestBody": {"required": True, "content": {
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary", "description": ".obj or ASCII .ply"}}}}}}}


def _found(session: Session, vessel_id: int) -> Vessel:
    vessel = repo.get_vessel(session, vessel_id)
    if vessel is None:
        raise HTTPException(404, f"vessel {vessel_id} does not exist")
    return vessel


def _stored(request: Request, vessel: Vessel) -> set[int]:
    data_dir = request.app.state.settings.data_dir
    return {t.id for t in vessel.targets if docs.mesh_file(data_dir, vessel.id, t.id)}


def _content_type(request: Request) -> str:
    return parse_options_header(request.headers.get("content-type", ""))[0].decode(
        "latin-1").lower()


async def _body(request: Request, limit: int) -> bytes:
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > limit:
            raise HTTPException(413, f"the body exceeds {limit} bytes")
    return bytes(body)


async def _upload_parts(request: Request) -> tuple[bytes, dict[str, bytes]]:
    """(vessel.json bytes, {mesh file name: bytes}) of the request (413/415/422)."""
    kind = _content_type(request)
    length = request.headers.get("content-length", "")
    limit = docs.MAX_DOCUMENT_BYTES + _MAX_MESHES * docs.MAX_MESH_BYTES
    if length.isdigit() and int(length) > limit:
        raise HTTPException(413, f"the body exceeds {limit} bytes")
    if kind == "application/json":
        return await _body(request, docs.MAX_DOCUMENT_BYTES), {}
    if kind != "multipart/form-data":
        raise HTTPException(415, "send vessel.json as application/json, or a multipart form "
                                 "with a 'file' part (vessel.json) and 'mesh' parts "
                                 f"(got {kind or 'no content type'})")
    form = await request.form(max_files=_MAX_MESHES + 1, max_fields=5)
    document, meshes = None, {}
    for key, value in form.multi_items():
        if isinstance(value, str):
            raise HTTPException(422, f"form field {key!r}: only the file parts 'file' and "
                                     "'mesh' are read")
        data = await value.read()
        if key == "file" and document is None:
            document = data
        elif key == "mesh":
            name = PurePosixPath((value.filename or "").replace("\\", "/")).name
            if not name or name in meshes:
                raise HTTPException(422, f"mesh parts need distinct file names, got {name!r}")
            if len(data) > docs.MAX_MESH_BYTES:
                raise HTTPException(413, f"mesh {name!r} exceeds {docs.MAX_MESH_BYTES} bytes")
            meshes[name] = data
        else:
            raise HTTPException(422, f"unexpected form part {key!r}: send one 'file' "
                                     "(vessel.json) and any number of 'mesh' parts")
    if document is None:
        raise HTTPException(422, "the form has no file part named 'file' (vessel.json)")
    if len(document) > docs.MAX_DOCUMENT_BYTES:
        raise HTTPException(413, f"vessel.json exceeds {docs.MAX_DOCUMENT_BYTES} bytes")
    return document, meshes


def _create(request: Request, raw: bytes, meshes: dict[str, bytes]) -> VesselOut:
    settings = request.app.state.settings
    prepared = docs.prepare_vessel(docs.parse_document(raw), meshes, settings.data_dir / "uploads")
    vessel = prepared.vessel
    written = []
    try:
        with session_scope(request.app.state.sessions) as session:
            other = repo.get_vessel_by_name(session, vessel.name)
            if other is not None:
                raise HTTPException(409, f"a vessel named {vessel.name!r} exists already "
                                         f"(id {other.id}); rename it in vessel.json")
            rows = [(t.name, t.kind, t.points_m) for t in vessel.targets]
            created = repo.create_vessel(session, vessel.name, prepared.document, rows,
                                         scale=vessel.scale)
            for target in created.targets:
                if target.name in prepared.meshes:
                    data, suffix = prepared.meshes[target.name]
                    written.append(docs.store_mesh(settings.data_dir, created.id, target.id,
                                                   data, suffix))
            stored = {t.id for t in created.targets if t.name in prepared.meshes}
            return vessel_out(created, stored, prepared.warnings)
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        raise


@router.post("", status_code=201, response_model=VesselOut, openapi_extra=_CREATE_BODY,
             responses={409: {"description": "The name is in use"},
                        413: {"description": "Too large"}, 415: {"description": "Wrong type"},
                        422: {"description": "Malformed vessel.json or mesh (field named)"}})
async def create_vessel(request: Request, response: Response, principal: AdminDep) -> VesselOut:
    """Add a vessel from vessel.json (and the meshes it names)."""
    raw, meshes = await _upload_parts(request)
    out = await run_in_threadpool(_create, request, raw, meshes)
    response.headers["Location"] = f"{API_PREFIX}/vessels/{out.id}"
    return out


@router.get("", response_model=Page[VesselOut])
def list_vessels(request: Request, session: SessionDep, principal: ViewerDep,
                 limit: Limit = 50, offset: Offset = 0,
                 sort: VesselSort = "name") -> Page[VesselOut]:
    """Vessels, a page at a time."""
    column, descending = split_sort(sort)
    page = repo.page_vessels(session, column, descending, limit, offset)
    return Page[VesselOut](items=[vessel_out(v, _stored(request, v)) for v in page.items],
                           total=page.total, limit=limit, offset=offset)


@router.get("/{vessel_id}", response_model=VesselOut, responses=_NOT_FOUND)
def get_vessel(vessel_id: Id, request: Request, session: SessionDep,
               principal: ViewerDep) -> VesselOut:
    """One vessel with its targets and document."""
    vessel = _found(session, vessel_id)
    return vessel_out(vessel, _stored(request, vessel))


@router.delete("/{vessel_id}", status_code=204, response_class=Response,
               responses={**_NOT_FOUND, 409: {"description": "Sources measure it"}})
def delete_vessel(vessel_id: Id, request: Request, principal: AdminDep) -> Response:
    """Delete a vessel, its targets and their mesh files."""
    with session_scope(request.app.state.sessions) as session:
        _found(session, vessel_id)
        n = repo.count_vessel_sources(session, vessel_id)
        if n:
            raise HTTPException(409, f"vessel {vessel_id} is measured by {n} source(s): "
                                     "delete them first (DELETE /api/v1/sources/{id})")
        repo.delete_vessel(session, vessel_id)
    docs.remove_folder(request.app.state.settings.data_dir, vessel_id)
    return Response(status_code=204)


@router.get("/{vessel_id}/targets", response_model=list[TargetOut], responses=_NOT_FOUND)
def list_targets(vessel_id: Id, request: Request, session: SessionDep,
                 principal: ViewerDep) -> list[TargetOut]:
    """A vessel's targets."""
    vessel = _found(session, vessel_id)
    return vessel_out(vessel, _stored(request, vessel)).targets


def _target(session: Session, vessel_id: int, target_id: int):  # noqa: ANN202 - Target
    target = repo.get_target(session, vessel_id, target_id)
    if target is None:
        raise HTTPException(404, f"vessel {vessel_id} has no target {target_id}")
    return target


@router.get("/{vessel_id}/targets/{target_id}", response_model=TargetOut, responses=_NOT_FOUND)
def get_target(vessel_id: Id, target_id: Id, request: Request, session: SessionDep,
               principal: ViewerDep) -> TargetOut:
    """One target."""
    vessel = _found(session, vessel_id)
    target = _target(session, vessel_id, target_id)
    return target_out(target, vessel.vessel_json, target.id in _stored(request, vessel))


@router.get("/{vessel_id}/targets/{target_id}/mesh", response_class=FileResponse,
            responses={**_NOT_FOUND, 200: {"content": {"model/obj": {}, "text/plain": {}}}})
def download_mesh(vessel_id: Id, target_id: Id, request: Request, session: SessionDep,
                  principal: ViewerDep) -> FileResponse:
    """The target's stored mesh file."""
    _found(session, vessel_id)
    _target(session, vessel_id, target_id)
    path = docs.mesh_file(request.app.state.settings.data_dir, vessel_id, target_id)
    if path is None:
        raise HTTPException(404, f"target {target_id} of vessel {vessel_id} has no stored mesh")
    media = "model/obj" if path.suffix == ".obj" else "text/plain"
    return FileResponse(path, media_type=media, filename=f"target-{target_id}{path.suffix}")


def _set_mesh(request: Request, vessel_id: int, target_id: int,
              upload: ReceivedUpload) -> TargetOut:
    settings = request.app.state.settings
    with session_scope(request.app.state.sessions) as session:
        vessel = _found(session, vessel_id)
        target = _target(session, vessel_id, target_id)
        if target.kind != "points":
            raise HTTPException(422, f"target {target.name!r} is a {target.kind}: only a points "
                                     "target takes a mesh")
        parsed = next(t for t in docs.parse_vessel(vessel.vessel_json).targets
                      if t.name == target.name)
        data = upload.path.read_bytes()
        faces, _ = docs.mesh_faces(data, upload.path.suffix.lower(), parsed,
                                f"mesh {upload.filename!r}", settings.data_dir / "uploads")
        document = docs.with_faces(vessel.vessel_json, target.name, faces, upload.filename)
        repo.replace_document(session, vessel_id, document)
        docs.store_mesh(settings.data_dir, vessel_id, target_id, data, upload.path.suffix.lower())
        return target_out(target, document, True)


@router.put("/{vessel_id}/targets/{target_id}/mesh", response_model=TargetOut,
            openapi_extra=_MESH_BODY,
            responses={**_NOT_FOUND, 413: {"description": "Too large"},
                       415: {"description": "Not multipart, or not .obj/.ply"},
                       422: {"description": "The mesh does not fit the target's points"}})
async def upload_mesh(vessel_id: Id, target_id: Id, request: Request,
                      principal: AdminDep) -> TargetOut:
    """Send (or replace) the mesh of a points target: its edges are then measured."""
    upload = await receive_upload(request, request.app.state.settings.data_dir / "uploads",
                                  "file", docs.MAX_MESH_BYTES)
    try:
        return await run_in_threadpool(_set_mesh, request, vessel_id, target_id, upload)
    finally:
        upload.path.unlink(missing_ok=True)
