"""Camera calibrations: ``/api/v1/cameras/{id}/calibrations`` (viewers read, admins write).

Two ways to add one (it becomes the camera's active calibration unless ``activate=false``):

- ``POST .../calibrations`` with a calibration file, read by the formats layer: camera.json
  (``application/json``), or OpenCV FileStorage YAML/XML from ``calibrateCamera`` tools
  (``application/x-yaml``, ``application/xml``), or any of them as the ``file`` part of a
  multipart form. At most :data:`MAX_CALIBRATION_BYTES` (413 beyond); another content type
  is 415; a malformed file is 422 naming the field (e.g. ``camera_matrix``).
- ``POST .../calibrations/images``: views of a chessboard or ChArUco board (multipart
  ``images`` parts, the ``board`` spec as for ``vesselmotion calibrate --board``),
  calibrated by the engine (``vision.calibration``). The answer shows the overall RMS
  reprojection error and each view's (px), the views suggested for removal (RMS above
  twice the median) and the views where no board was found. A file that is not an image
  is 415; no usable board in enough views is 422.

The active calibration is the one new recordings and streams use (a job keeps a copy of
the calibration it started with). The active calibration cannot be deleted (409).
"""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Annotated

import cv2
import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, Query, Request, Response, UploadFile
from python_multipart.multipart import parse_options_header
from starlette.concurrency import run_in_threadpool

from ...db.repositories import cameras as repo
from ...db.session import session_scope
from ...errors import CalibrationError, FormatError
from ...formats.camera import camera_to_dict, read_camera
from ...vision.calibration import calibrate, parse_board, parse_calibration_flags
from ..access import AdminDep, ViewerDep
from ..deps import SessionDep
from ..schemas.cameras import CAMERA_JSON_EXAMPLE, CalibrationOut, calibration_out
from ..schemas.common import API_PREFIX, Id
from ..uploads import receive_upload
from .cameras import found_camera

__all__ = ["router", "MAX_CALIBRATION_BYTES", "MAX_VIEWS"]

router = APIRouter(prefix=f"{API_PREFIX}/cameras/{{camera_id}}/calibrations",
                   tags=["cameras"])

#: Largest calibration file accepted.
MAX_CALIBRATION_BYTES = 1_000_000
#: Most board views one calibration request may carry.
MAX_VIEWS = 200
_SUFFIX_OF_TYPE = {"application/json": ".json", "application/x-yaml": ".yml",
                   "application/yaml": ".yml", "text/yaml": ".yml", "text/x-yaml": ".yml",
                   "application/xml": ".xml", "text/xml": ".xml"}
_FILE_SUFFIXES = (".json", ".yml", ".yaml", ".xml")
_NOT_FOUND = {404: {"description": "No such camera or calibration"}}

_UPLOAD_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"type": "object", "description": "camera.json"},
                         "example": CAMERA_JSON_EXAMPLE},
    "application/x-yaml": {"schema": {"type": "string"},
                           "example": "%YAML:1.0\ncamera_matrix: !!opencv-matrix ...\n"},
    "application/xml": {"schema": {"type": "string"}},
    "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary",
                 "description": "camera.json, .yml/.yaml or .xml"}}}}}}}


def _found_calibration(session, camera_id: int, calibration_id: int):  # noqa: ANN001, ANN202
    found_camera(session, camera_id)
    calibration = repo.get_calibration(session, camera_id, calibration_id)
    if calibration is None:
        raise HTTPException(404, f"camera {camera_id} has no calibration {calibration_id}")
    return calibration


@router.get("", response_model=list[CalibrationOut], responses=_NOT_FOUND)
def list_calibrations(camera_id: Id, session: SessionDep,
                      principal: ViewerDep) -> list[CalibrationOut]:
    """A camera's calibrations, oldest first."""
    found_camera(session, camera_id)
    return [calibration_out(c) for c in repo.list_calibrations(session, camera_id)]


@router.get("/{calibration_id}", response_model=CalibrationOut, responses=_NOT_FOUND)
def get_calibration(camera_id: Id, calibration_id: Id, session: SessionDep,
                    principal: ViewerDep) -> CalibrationOut:
    """One calibration."""
    return calibration_out(_found_calibration(session, camera_id, calibration_id))


async def _received_file(request: Request, folder: Path) -> tuple[Path, str]:
    """The calibration file on disk and the client's name for it (413/415 as documented)."""
    content_type = parse_options_header(request.headers.get("content-type", ""))[0].decode(
        "latin-1").lower()
    length = request.headers.get("content-length", "")
    if length.isdigit() and int(length) > MAX_CALIBRATION_BYTES + 10_000:
        raise HTTPException(413, f"a calibration file is at most {MAX_CALIBRATION_BYTES} bytes")
    if content_type == "multipart/form-data":
        upload = await receive_upload(request, folder, "file", MAX_CALIBRATION_BYTES)
        return upload.path, upload.filename or "upload"
    suffix = _SUFFIX_OF_TYPE.get(content_type)
    if suffix is None:
        raise HTTPException(415, "send camera.json as application/json, OpenCV YAML/XML as "
                                 "application/x-yaml or application/xml, or a multipart form "
                                 f"with a 'file' part (got {content_type or 'no content type'})")
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_CALIBRATION_BYTES:
            raise HTTPException(413, f"a calibration file is at most {MAX_CALIBRATION_BYTES} bytes")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{uuid.uuid4().hex}{suffix}"
    path.write_bytes(bytes(body))
    return path, f"upload{suffix}"


def _read_calibration(path: Path, client_name: str) -> dict:
    if path.suffix.lower() not in _FILE_SUFFIXES:
        raise HTTPException(415, f"{client_name}: name the file .json, .yml, .yaml or .xml")
    try:
        return camera_to_dict(read_camera(path))
    except FormatError as err:
        raise HTTPException(422, str(err).replace(str(path), client_name)) from None


def _check_camera(request: Request, camera_id: int) -> None:
    with session_scope(request.app.state.sessions) as session:
        found_camera(session, camera_id)


def _store(request: Request, camera_id: int, doc: dict, activate: bool, method: str,
           report: dict) -> CalibrationOut:
    with session_scope(request.app.state.sessions) as session:
        found_camera(session, camera_id)
        calibration = repo.add_calibration(session, camera_id, doc, activate, method, report)
        return calibration_out(calibration)


@router.post("", status_code=201, response_model=CalibrationOut, openapi_extra=_UPLOAD_BODY,
             responses={**_NOT_FOUND, 413: {"description": "File too large"},
                        415: {"description": "Not a calibration file type"},
                        422: {"description": "Malformed calibration (the field is named)"}})
async def upload_calibration(camera_id: Id, request: Request, response: Response,
                             principal: AdminDep,
                             activate: bool = Query(True, description="Make it the active one."),
                             ) -> CalibrationOut:
    """Add a calibration from camera.json or an OpenCV YAML/XML file."""
    await run_in_threadpool(_check_camera, request, camera_id)  # 404 before reading a body
    path, name = await _received_file(request, request.app.state.settings.data_dir / "uploads")
    try:
        doc = await run_in_threadpool(_read_calibration, path, name)
    finally:
        path.unlink(missing_ok=True)
    out = await run_in_threadpool(_store, request, camera_id, doc, activate, "file",
                                  {"filename": name})
    response.headers["Location"] = f"{API_PREFIX}/cameras/{camera_id}/calibrations/{out.id}"
    return out


def _views(images: list[UploadFile]) -> list[tuple[str, np.ndarray]]:
    if not images:
        raise HTTPException(422, "images: send the board views as 'images' parts")
    if len(images) > MAX_VIEWS:
        raise HTTPException(422, f"images: at most {MAX_VIEWS} views, got {len(images)}")
    views = []
    for i, image in enumerate(images):
        name = image.filename or f"view {i + 1}"
        data = np.frombuffer(image.file.read(), dtype=np.uint8)
        grey = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data.size else None
        if grey is None:
            raise HTTPException(415, f"{name}: not an image OpenCV can decode (PNG, JPEG, "
                                     "TIFF, BMP...)")
        views.append((name, grey))
    return views


@router.post("/images", status_code=201, response_model=CalibrationOut,
             responses={**_NOT_FOUND, 415: {"description": "A part is not an image"},
                        422: {"description": "Bad board spec, or too few usable views"}})
def calibrate_from_images(
        camera_id: Id, request: Request, response: Response, principal: AdminDep,
        images: Annotated[list[UploadFile], File(description="Views of the board.")],
        board: Annotated[str, Form(max_length=200, examples=["chessboard:9x6:0.025"],
                                   description="chessboard:COLSxROWS:SQUARE_M (inner "
                                   "corners) or charuco:SQUARESXxSQUARESY:SQUARE_M:MARKER_M:DICT")],
        flags: Annotated[str, Form(max_length=500, description="Comma-separated OpenCV "
                                   "calibration flags, e.g. 'fix-aspect,zero-tangent'.")] = "",
        activate: Annotated[bool, Form(description="Make it the active one.")] = True,
) -> CalibrationOut:
    """Calibrate the camera from views of a board and store the result."""
    _check_camera(request, camera_id)
    try:
        spec, flag_bits = parse_board(board), parse_calibration_flags(flags)
        result = calibrate(_views(images), spec, flag_bits)
    except CalibrationError as err:
        raise HTTPException(422, str(err)) from None
    drops = set(result.suggested_drops)
    report = {"board": board, "flags": flags, "n_views": len(images),
              "per_view": [{"view": n, "rms_px": e, "drop_suggested": n in drops}
                           for n, e in result.per_view],
              "suggested_drops": list(result.suggested_drops),
              "skipped": [{"view": n, "reason": r} for n, r in result.skipped]}
    out = _store(request, camera_id, camera_to_dict(result.camera), activate, "images", report)
    response.headers["Location"] = f"{API_PREFIX}/cameras/{camera_id}/calibrations/{out.id}"
    return out


@router.post("/{calibration_id}/activate", response_model=CalibrationOut, responses=_NOT_FOUND)
def activate_calibration(camera_id: Id, calibration_id: Id, request: Request,
                         principal: AdminDep) -> CalibrationOut:
    """Make this the camera's active calibration."""
    with session_scope(request.app.state.sessions) as session:
        _found_calibration(session, camera_id, calibration_id)
        return calibration_out(repo.activate_calibration(session, calibration_id))


@router.delete("/{calibration_id}", status_code=204, response_class=Response,
               responses={**_NOT_FOUND, 409: {"description": "It is the active calibration"}})
def delete_calibration(camera_id: Id, calibration_id: Id, request: Request,
                       principal: AdminDep) -> Response:
    """Delete a calibration that is not the active one."""
    with session_scope(request.app.state.sessions) as session:
        calibration = _found_calibration(session, camera_id, calibration_id)
        if calibration.active:
            raise HTTPException(409, f"calibration {calibration_id} is camera {camera_id}'s "
                                     "active one: activate another first")
        repo.delete_calibration(session, calibration_id)
    return Response(status_code=204)
