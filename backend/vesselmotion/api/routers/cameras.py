"""Cameras: ``/api/v1/cameras`` (viewers read, admins write); calibrations are in
``calibrations.py``.

A camera belongs to one berth and its name is unique there (409). Its ``stream_url``
must be an rtsp(s):// or http(s):// URL; a log-in written into the URL is stored as the
camera's credentials (``PUT /cameras/{id}/credentials``) and removed from the URL, and no
answer ever contains it. A camera whose recordings or streams are stored cannot be
deleted (409: delete those sources first).
"""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Query, Request, Response
from sqlalchemy.orm import Session

from ...db.models import Camera
from ...db.repositories import cameras as repo
from ...db.session import session_scope
from ...errors import VideoOpenError
from ...ingest.stream import check_stream_url, split_credentials
from ..access import AdminDep, ViewerDep
from ..deps import SessionDep
from ..schemas.cameras import (CameraIn, CameraOut, CameraPatch, CameraSort, CredentialsIn,
                               camera_out)
from ..schemas.common import API_PREFIX, MAX_ID, Id, Limit, Offset, Page, split_sort
from .berths import found_berth

__all__ = ["router", "found_camera", "camera_body"]

router = APIRouter(prefix=f"{API_PREFIX}/cameras", tags=["cameras"])

_NOT_FOUND = {404: {"description": "No camera with this id"}}


def found_camera(session: Session, camera_id: int) -> Camera:
    """The camera, or 404."""
    camera = repo.get_camera(session, camera_id)
    if camera is None:
        raise HTTPException(404, f"camera {camera_id} does not exist")
    return camera


def camera_body(session: Session, camera: Camera) -> CameraOut:
    """The answer for a camera (credentials only as a yes/no)."""
    active = repo.active_calibration(session, camera.id)
    return camera_out(camera, repo.get_credentials(session, camera.id) is not None,
                      None if active is None else active.id)


def _checked_url(url: str | None) -> tuple[str | None, object | None]:
    """(URL without log-in, the log-in or None); 422 for a URL that is not a stream."""
    if url is None:
        return None, None
    try:
        check_stream_url(url)
    except VideoOpenError as err:
        raise HTTPException(422, f"stream_url: {err}") from None
    return split_credentials(url)


def _name_free(session: Session, berth_id: int, name: str, camera_id: int | None = None) -> None:
    for other in repo.list_cameras(session, berth_id):
        if other.name == name and other.id != camera_id:
            raise HTTPException(409, f"berth {berth_id} has a camera named {name!r} already "
                                     f"(id {other.id}); choose another name")


@router.get("", response_model=Page[CameraOut])
def list_cameras(session: SessionDep, principal: ViewerDep, limit: Limit = 50,
                 offset: Offset = 0, sort: CameraSort = "name",
                 berth_id: int | None = Query(None, ge=1, le=MAX_ID,
                                              description="Only this berth's cameras.")
                 ) -> Page[CameraOut]:
    """Cameras, a page at a time."""
    column, descending = split_sort(sort)
    page = repo.page_cameras(session, berth_id, column, descending, limit, offset)
    return Page[CameraOut](items=[camera_body(session, c) for c in page.items],
                           total=page.total, limit=limit, offset=offset)


@router.post("", status_code=201, response_model=CameraOut,
             responses={404: {"description": "No such berth"},
                        409: {"description": "The berth has a camera of this name"}})
def create_camera(body: CameraIn, request: Request, response: Response,
                  principal: AdminDep) -> CameraOut:
    """Add a camera to a berth."""
    url, login = _checked_url(body.stream_url)
    with session_scope(request.app.state.sessions) as session:
        found_berth(session, body.berth_id)
        _name_free(session, body.berth_id, body.name)
        camera = repo.create_camera(session, body.berth_id, body.name, url)
        if login is not None:
            repo.set_credentials(session, camera.id, login.username, login.password)
        out = camera_body(session, camera)
    response.headers["Location"] = f"{API_PREFIX}/cameras/{out.id}"
    return out


@router.get("/{camera_id}", response_model=CameraOut, responses=_NOT_FOUND)
def get_camera(camera_id: Id, session: SessionDep, principal: ViewerDep) -> CameraOut:
    """One camera."""
    return camera_body(session, found_camera(session, camera_id))


@router.patch("/{camera_id}", response_model=CameraOut,
              responses={**_NOT_FOUND, 409: {"description": "The name is in use at the berth"}})
def update_camera(camera_id: Id, body: CameraPatch, request: Request,
                  principal: AdminDep) -> CameraOut:
    """Rename a camera or change its stream URL."""
    changes = body.model_dump(exclude_unset=True)
    if changes.get("name", "") is None:
        raise HTTPException(422, "name: a camera keeps a name; give a new one or leave it out")
    login = None
    if "stream_url" in changes:
        changes["stream_url"], login = _checked_url(changes["stream_url"])
    with session_scope(request.app.state.sessions) as session:
        camera = found_camera(session, camera_id)
        if "name" in changes:
            _name_free(session, camera.berth_id, changes["name"], camera_id)
        repo.update_camera(session, camera_id, **changes)
        if login is not None:
            repo.set_credentials(session, camera_id, login.username, login.password)
        return camera_body(session, camera)


@router.delete("/{camera_id}", status_code=204, response_class=Response,
               responses={**_NOT_FOUND, 409: {"description": "Sources use the camera"}})
def delete_camera(camera_id: Id, request: Request, principal: AdminDep) -> Response:
    """Delete a camera with its calibrations and credentials."""
    with session_scope(request.app.state.sessions) as session:
        found_camera(session, camera_id)
        n = repo.count_camera_sources(session, camera_id)
        if n:
            raise HTTPException(409, f"camera {camera_id} recorded or streamed {n} source(s): "
                                     "delete them first (DELETE /api/v1/sources/{id})")
        repo.delete_camera(session, camera_id)
    return Response(status_code=204)


@router.put("/{camera_id}/credentials", status_code=204, response_class=Response,
            responses=_NOT_FOUND)
def set_credentials(camera_id: Id, body: CredentialsIn, request: Request,
                    principal: AdminDep) -> Response:
    """Store (or replace) the camera's stream log-in; it is never returned."""
    with session_scope(request.app.state.sessions) as session:
        found_camera(session, camera_id)
        repo.set_credentials(session, camera_id, body.username, body.password)
    return Response(status_code=204)


@router.delete("/{camera_id}/credentials", status_code=204, response_class=Response,
               responses=_NOT_FOUND)
def delete_credentials(camera_id: Id, request: Request, principal: AdminDep) -> Response:
    """Forget the camera's stream log-in."""
    with session_scope(request.app.state.sessions) as session:
        found_camera(session, camera_id)
        repo.delete_credentials(session, camera_id)
    return Response(status_code=204)
