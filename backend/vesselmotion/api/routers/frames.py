"""Pictures for the dashboard: frames of sources with the tracked model drawn on them,
camera snapshots for seeding, and the demo camera.

- ``GET /api/v1/sources/{id}/frame?frame=N``: JPEG of frame N of a recording (default 0),
  or a stream's current picture.
- ``GET /api/v1/sources/{id}/overlay?frame=N``: the same picture as a *frame view* (below)
  with, when that frame was measured, where the vessel's target points project: the
  operator sees the model's edges on the picture and so whether tracking is right.
- ``GET /api/v1/cameras/{id}/snapshot?vessel_id=V``: a frame view of the camera's stream
  now (to seed a stream before starting it).
- ``POST /api/v1/frames/first`` (multipart ``file`` [+ ``vessel_id``]): a frame view of a
  video's first frame (to seed it before the upload); the file is not kept.
- ``GET /demo/stream.mjpeg``: the demo camera (``vesselmotion demo install``), 404 otherwise.

A frame view is JSON: ``image`` (a ``data:image/jpeg`` URL), ``image_size`` [w, h] px,
``source_id``, ``frame``, ``t`` (s; POSIX UTC for streams), ``targets`` (each ``name``,
``kind``, ``points`` (names), ``points_m`` ({name: [x, y, z]} vessel axes, m) and ``edges``
(pairs of point names)), ``projected``
({target: {point: [x, y] px}} in raw image pixels, or null), ``sample`` (the measurement
drawn: ``frame``, ``t``, ``status``, ``rms_px``, ``n_points``) and ``note`` (why nothing is
drawn, or null).

Poses come from the stored motions: ``T_cam_from_vessel(t) = T_ref @ T_earth_from_vessel(t)``
with ``T_ref`` the job's (recordings) or the live session's (streams) reference pose — the
inverse of ``motion.poses.motions_from_poses``. A stream's picture is taken by a second
connection to the camera, so it is drawn with the measured sample nearest its capture time.
"""

from __future__ import annotations

import base64
import threading
import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import JSONResponse, Response, StreamingResponse
from sqlalchemy.orm import Session

from ...db.repositories import cameras, samples, sources, vessels
from ...db.session import session_scope
from ...demo.feed import demo_camera
from ...errors import VesselMotionError
from ...formats.camera import camera_from_dict
from ...formats.vessel import vessel_from_dict
from ...ingest.sources import open_source
from ...ingest.stream import Credentials, LiveStream, StreamOptions
from ...live.channel import app_channel
from ...motion.poses import poses_from_motions
from ...targets import Vessel
from ...vision.camera import CameraModel
from ..access import OperatorDep, ViewerDep
from ..deps import SessionDep
from ..uploads import receive_upload

__all__ = ["router"]

router = APIRouter(tags=["frames"])

_JPEG_QUALITY = 85
_SNAPSHOT_TTL_S = 1.5
_SNAPSHOT_OPTIONS = StreamOptions(open_timeout_s=5.0, read_timeout_s=5.0)
#: A stream sample further than this from the picture's capture time is not drawn on it.
_MATCH_S = 1.0


@dataclass(frozen=True)
class _Picture:
    image: np.ndarray  # (H, W) uint8
    frame: int | None
    t_s: float | None


@dataclass(frozen=True)
class _Model:
    """What is needed to draw a source's vessel: camera, vessel, reference pose."""

    camera: CameraModel | None
    vessel: Vessel | None
    T_ref: np.ndarray | None


def _jpeg(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, _JPEG_QUALITY])
    if not ok:
        raise HTTPException(500, "the frame could not be encoded as JPEG")
    return data.tobytes()


def _targets(vessel: Vessel | None) -> list[dict[str, Any]]:
    if vessel is None:
        return []
    return [{"name": t.name, "kind": t.kind, "points": list(t.point_names),
             "points_m": {n: [round(float(v), 6) for v in p] for n, p in t.points_m.items()},
             "edges": [list(e) for e in t.edges]} for t in vessel.targets]


def _projected(model: _Model, motions: np.ndarray) -> dict[str, dict[str, list[float]]]:
    """Raw pixel positions of every target point at the pose of ``motions`` (m, deg)."""
    T = model.T_ref @ poses_from_motions(motions)[0]
    out = {}
    for target in model.vessel.targets:
        xy = model.camera.project_pose(target.points_array(), T[:3, :3], T[:3, 3])
        out[target.name] = {n: [round(float(x), 2), round(float(y), 2)]
                            for n, (x, y) in zip(target.point_names, xy)}
    return out


def _view(picture: _Picture, model: _Model, sample: dict[str, Any] | None, note: str | None,
          source_id: int | None = None) -> dict[str, Any]:
    h, w = picture.image.shape[:2]
    projected = None
    if sample is not None and sample.get("status") == "ok" and note is None:
        if model.camera is None or model.vessel is None or model.T_ref is None:
            note = "no reference pose stored yet: nothing to draw"
        else:
            motions = np.array([[sample[k] for k in ("surge", "sway", "heave", "roll", "pitch", "yaw")]],
                               dtype=float)
            projected = _projected(model, motions)
    elif sample is not None and note is None:
        note = f"frame {sample.get('frame')} has no measurement ({sample.get('status')})"
    kept = None if sample is None else {k: sample.get(k) for k in ("frame", "t", "status", "rms_px",
                                                                   "n_points")}
    return {"source_id": source_id, "frame": picture.frame, "t": picture.t_s,
            "image": "data:image/jpeg;base64," + base64.b64encode(_jpeg(picture.image)).decode(),
            "image_size": [int(w), int(h)], "targets": _targets(model.vessel),
            "projected": projected, "sample": _clean(kept), "note": note}


def _clean(d: dict[str, Any] | None) -> dict[str, Any] | None:
    if d is None:
        return None
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()}


# ------------------------------------------------------------------ recordings
def _recording_picture(path: str, frame: int, fps: float | None) -> _Picture:
    start_s = max(0.0, (frame - 0.5) / fps) if fps and frame > 0 else None
    try:
        with open_source(path, start_s=start_s) as src:
            for f in src:
                if f.index >= frame:
                    if f.image is None:
                        raise HTTPException(422, f"frame {f.index} of the recording does not decode")
                    return _Picture(f.image, f.index, f.t_s)
    except VesselMotionError as err:
        raise HTTPException(410, f"the recording's video cannot be read any more: {err}") from None
    raise HTTPException(404, f"the recording has no frame {frame}")


def _recording_model(session: Session, source) -> _Model:  # noqa: ANN001 - Source
    job = source.jobs[-1] if source.jobs else None  # the newest run (ordered by id)
    config = (job.config or {}) if job is not None else {}
    camera_doc = config.get("camera")
    if camera_doc is None:
        active = cameras.active_calibration(session, source.camera_id)
        camera_doc = None if active is None else active.camera_json
    vessel_doc = config.get("vessel") or _vessel_json(session, source.vessel_id)
    reference = (job.reference or {}).get("T_cam_from_vessel") if job is not None else None
    return _model(camera_doc, vessel_doc, reference)


def _model(camera_doc, vessel_doc, reference) -> _Model:  # noqa: ANN001 - JSON documents
    try:
        camera = None if camera_doc is None else camera_from_dict(camera_doc, "camera")
        vessel = None if vessel_doc is None else vessel_from_dict(vessel_doc, "vessel")
    except (VesselMotionError, ValueError) as err:
        raise HTTPException(422, f"the stored camera or vessel is unusable: {err}") from None
    T_ref = None if reference is None else np.asarray(reference, dtype=float)
    return _Model(camera, vessel, T_ref)


def _vessel_json(session: Session, vessel_id: int) -> dict[str, Any] | None:
    row = vessels.get_vessel(session, vessel_id)
    return None if row is None else row.vessel_json


def _recording_sample(session: Session, source_id: int, picture: _Picture) -> dict[str, Any] | None:
    if picture.t_s is None:
        return None
    series = samples.samples_in_range(session, source_id, picture.t_s - 0.5, picture.t_s + 0.5)
    for k in range(len(series.t_s)):
        if int(series.frame[k]) == picture.frame:
            return _sample_dict(series, k)
    return None


def _sample_dict(series, k: int) -> dict[str, Any]:  # noqa: ANN001 - MotionSeries
    row = {"frame": int(series.frame[k]), "t": float(series.t_s[k]), "status": series.status[k],
           "rms_px": float(series.rms_px[k]), "n_points": int(series.n_points[k])}
    row.update(zip(("surge", "sway", "heave", "roll", "pitch", "yaw"),
                   (float(v) for v in series.motions[k])))
    return row


# ---------------------------------------------------------------------- streams
_snapshots: dict[str, tuple[float, _Picture]] = {}
_snapshot_locks: dict[str, threading.Lock] = {}
_locks_guard = threading.Lock()


def _snapshot(url: str, credentials: Credentials | None) -> _Picture:
    """The stream's current picture (a fresh connection; the last one kept 1.5 s)."""
    with _locks_guard:
        lock = _snapshot_locks.setdefault(url, threading.Lock())
    with lock:
        kept = _snapshots.get(url)
        if kept is not None and time.monotonic() - kept[0] < _SNAPSHOT_TTL_S:
            return kept[1]
        try:
            with LiveStream(url, credentials, _SNAPSHOT_OPTIONS) as stream:
                stream.open()
                frame = next(iter(stream.frames()), None)
        except VesselMotionError as err:
            raise HTTPException(502, f"no picture from the camera: {err}") from None
        if frame is None:
            raise HTTPException(502, "the camera closed the connection before sending a picture")
        picture = _Picture(frame.image, None, frame.captured_s)
        _snapshots[url] = (time.monotonic(), picture)
        return picture


def _credentials(session: Session, camera_id: int) -> Credentials | None:
    login = cameras.get_credentials(session, camera_id)
    if login is None or not login.username:
        return None
    return Credentials(login.username, login.password or "")


def _nearest_live_sample(request: Request, source, t_s: float) -> dict[str, Any] | None:  # noqa: ANN001
    best, best_dt = None, _MATCH_S
    for message in app_channel(request.app).recent(source.berth_id):
        if message.get("type") == "sample" and message.get("source_id") == source.id:
            dt = abs(float(message["t"]) - t_s)
            if dt <= best_dt:
                best, best_dt = message, dt
    return best


def _stream_model(session: Session, source) -> _Model:  # noqa: ANN001 - Source
    active = cameras.active_calibration(session, source.camera_id)
    reference = (source.seed or {}).get("live_session", {}).get("reference_T_cam_from_vessel")
    return _model(None if active is None else active.camera_json,
                  _vessel_json(session, source.vessel_id), reference)


# ---------------------------------------------------------------------- routes
def _source(session: Session, source_id: int):  # noqa: ANN202 - Source
    source = sources.get_source(session, source_id)
    if source is None:
        raise HTTPException(404, f"source {source_id} does not exist")
    return source


def _picture_of(session: Session, source, frame: int) -> _Picture:  # noqa: ANN001
    if source.kind == "stream":
        return _snapshot(source.uri, _credentials(session, source.camera_id))
    return _recording_picture(source.uri, frame, source.fps)


@router.get("/api/v1/sources/{source_id}/frame", response_class=Response,
            responses={200: {"content": {"image/jpeg": {}}}})
def source_frame(source_id: int, session: SessionDep, _principal: ViewerDep,
                 frame: int = 0) -> Response:
    """Frame ``frame`` of a recording as JPEG (a stream: its current picture)."""
    if frame < 0:
        raise HTTPException(422, f"frame must be >= 0, got {frame}")
    picture = _picture_of(session, _source(session, source_id), frame)
    return Response(_jpeg(picture.image), media_type="image/jpeg",
                    headers={"Cache-Control": "no-store"})


@router.get("/api/v1/sources/{source_id}/overlay")
def source_overlay(source_id: int, session: SessionDep, request: Request, _principal: ViewerDep,
                   frame: int = 0) -> dict[str, Any]:
    """A frame view of a recording's frame (or a stream's current picture) with the model."""
    if frame < 0:
        raise HTTPException(422, f"frame must be >= 0, got {frame}")
    source = _source(session, source_id)
    picture = _picture_of(session, source, frame)
    if source.kind == "stream":
        model = _stream_model(session, source)
        sample = _nearest_live_sample(request, source, picture.t_s)
        note = None if sample is not None else "no live measurement within 1 s of this picture"
    else:
        model = _recording_model(session, source)
        sample = _recording_sample(session, source.id, picture)
        note = None if sample is not None else f"frame {picture.frame} is not measured (yet)"
    return _view(picture, model, sample, note, source.id)


@router.get("/api/v1/cameras/{camera_id}/snapshot")
def camera_snapshot(camera_id: int, session: SessionDep, _principal: OperatorDep,
                    vessel_id: int | None = None) -> dict[str, Any]:
    """A frame view of the camera's stream now (the vessel's points listed, none drawn)."""
    camera = cameras.get_camera(session, camera_id)
    if camera is None:
        raise HTTPException(404, f"camera {camera_id} does not exist")
    if not camera.stream_url:
        raise HTTPException(422, f"camera {camera_id} has no stream URL: set one, or seed on a "
                                 "recording's first frame")
    picture = _snapshot(camera.stream_url, _credentials(session, camera_id))
    vessel_doc = None if vessel_id is None else _vessel_json(session, vessel_id)
    if vessel_id is not None and vessel_doc is None:
        raise HTTPException(404, f"vessel {vessel_id} does not exist")
    return _view(picture, _model(None, vessel_doc, None), None, None)


@router.post("/api/v1/frames/first")
async def first_frame(request: Request, _principal: OperatorDep) -> JSONResponse:
    """A frame view of an uploaded video's first frame (multipart ``file``, ``vessel_id``)."""
    settings = request.app.state.settings
    upload = await receive_upload(request, settings.data_dir / "tmp", "file",
                                  settings.max_upload_bytes)
    try:
        picture = _first_picture(str(upload.path), upload.filename)
    finally:
        upload.path.unlink(missing_ok=True)
    vessel_doc = None
    if upload.fields.get("vessel_id"):
        with session_scope(request.app.state.sessions) as session:
            vessel_doc = _vessel_json(session, int(upload.fields["vessel_id"]))
    return JSONResponse(_view(picture, _model(None, vessel_doc, None), None, None))


def _first_picture(path: str, filename: str) -> _Picture:
    try:
        with open_source(path) as src:
            for f in src:
                if f.image is not None:
                    return _Picture(f.image, f.index, f.t_s)
    except VesselMotionError as err:
        raise HTTPException(415, str(err).replace(path, filename or "upload")) from None
    raise HTTPException(422, f"{filename}: no frame of the video decodes")


@router.get("/demo/stream.mjpeg", include_in_schema=False, response_model=None)
def demo_stream(request: Request) -> StreamingResponse | JSONResponse:
    """The demo camera: the demo clip looped at its frame rate as multipart JPEG."""
    camera = demo_camera(request.app.state.settings.data_dir)
    if camera is None:
        return JSONResponse({"detail": "the demo is not installed: vesselmotion demo install"},
                            status_code=404)
    return StreamingResponse(camera.parts(), media_type=f"multipart/x-mixed-replace; "
                                                        f"boundary={camera.boundary}")
