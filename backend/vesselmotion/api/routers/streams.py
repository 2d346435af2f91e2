"""Live camera streams: start, stop, list, health (``/api/v1/streams``).

Starting a stream creates a ``stream`` source with status ``live``; the stream manager
(``workers.streams``: inside this server without Redis, in ``vesselmotion streams run``
processes with Redis) picks it up within a second and runs it until it is stopped, across
restarts. The URL is stored and shown without credentials; a log-in (in the request's
``credentials`` or in the URL) is stored as the camera's credentials and never returned.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from datetime import datetime
from typing import Any

from fastapi import APIRouter, FastAPI, HTTPException, Request
from pydantic import BaseModel, ConfigDict, Field

from ...db.models import Source
from ...db.repositories import berths, cameras, sources, vessels
from ...errors import VesselMotionError
from ...formats.seed import seed_from_dict, seed_to_dict
from ...formats.vessel import vessel_from_dict
from ...ingest.stream import check_stream_url, split_credentials
from ...live.channel import app_channel
from ...vision.labelling import LabellingConfig
from ...workers.alarms import live_alarms
from ...workers.streams import StreamManager, health_key
from ..access import OperatorDep, ViewerDep
from ..deps import SessionDep

__all__ = ["router"]


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Without Redis the streams run in this process (the in-process channel reaches only it)."""
    channel = app_channel(app)
    manager = None
    if not app.state.settings.redis_url:
        manager = StreamManager(app.state.sessions, channel, alarms=live_alarms(
            app.state.sessions, channel, app.state.settings, app.state.celery))
        manager.start()
    app.state.stream_manager = manager
    try:
        yield
    finally:
        if manager is not None:
            manager.stop()
        channel.close()


router = APIRouter(prefix="/api/v1/streams", tags=["streams"], lifespan=_lifespan)


class CredentialsIn(BaseModel):
    """A camera's stream log-in."""

    model_config = ConfigDict(extra="forbid")
    username: str = Field(min_length=1, max_length=200)
    password: str = Field(default="", max_length=500)


class StreamStart(BaseModel):
    """``url`` defaults to the camera's stream URL; a log-in goes in ``credentials`` (or,
    percent-encoded, in the URL). ``seed`` is a seed.json document (its frame is ignored:
    it applies to the stream's first frame); without a seed the cuboid targets are found
    unaided, ``viewing_side`` (e.g. "starboard bow") resolving their symmetry. ``fps`` is
    the camera's nominal rate when the stream does not state it (MJPEG; default 25)."""

    model_config = ConfigDict(extra="forbid")
    berth_id: int
    camera_id: int
    vessel_id: int
    url: str | None = Field(default=None, max_length=2000)
    credentials: CredentialsIn | None = None
    seed: dict[str, Any] | None = None
    viewing_side: str | list[str] | None = None
    name: str | None = Field(default=None, max_length=200)
    fps: float | None = Field(default=None, gt=0, le=240)


class StreamOut(BaseModel):
    """A stream source (never its credentials)."""

    id: int
    name: str | None
    berth_id: int
    camera_id: int
    vessel_id: int
    url: str
    status: str
    fps: float | None
    seeded: bool
    viewing_side: str | list[str] | None
    created_at: datetime


def _out(source: Source) -> StreamOut:
    doc = source.seed or {}
    return StreamOut(id=source.id, name=source.name, berth_id=source.berth_id,
                     camera_id=source.camera_id, vessel_id=source.vessel_id, url=source.uri,
                     status=source.status, fps=source.fps, seeded="targets" in doc,
                     viewing_side=doc.get("viewing_side"), created_at=source.created_at)


def _unprocessable(detail: str) -> HTTPException:
    return HTTPException(status_code=422, detail=detail)


def _checked_document(body: StreamStart, vessel_json: dict[str, Any]) -> dict[str, Any]:
    """The source's seed document: the seed (checked against the vessel) and viewing side."""
    try:
        vessel = vessel_from_dict(vessel_json, f"vessel {body.vessel_id}")
        seed = None if body.seed is None else seed_from_dict(body.seed, "seed", vessel)
        side = LabellingConfig(viewing_side=body.viewing_side or ()).viewing_side
    except (VesselMotionError, ValueError) as err:
        raise _unprocessable(str(err)) from None
    if seed is None and not any(t.kind == "cuboid" for t in vessel.targets):
        raise _unprocessable(f"vessel {body.vessel_id} has no cuboid target to find unaided: "
                             "give a seed")
    # Only the seed's own fields: "live_session" is the service's (see workers.streams).
    doc: dict[str, Any] = seed_to_dict(seed) if seed is not None else {}
    doc["viewing_side"] = " ".join(side)
    return doc


def _stream_url(body: StreamStart, camera_url: str | None) -> tuple[str, CredentialsIn | None]:
    url = body.url or camera_url
    if not url:
        raise _unprocessable(f"camera {body.camera_id} has no stream URL: give url")
    try:
        check_stream_url(url)
    except VesselMotionError as err:
        raise _unprocessable(str(err)) from None
    bare, in_url = split_credentials(url)
    login = body.credentials or (CredentialsIn(username=in_url.username, password=in_url.password)
                                 if in_url is not None and in_url.username else None)
    return bare, login


def _live_on_camera(session: SessionDep, camera_id: int) -> Source | None:
    for source in sources.list_sources(session):
        if source.kind == "stream" and source.camera_id == camera_id and source.status == "live":
            return source
    return None


@router.post("", status_code=201, response_model=StreamOut)
def start_stream(body: StreamStart, session: SessionDep, request: Request,
                 principal: OperatorDep) -> StreamOut:
    """Start measuring a live camera stream."""
    if berths.get_berth(session, body.berth_id) is None:
        raise HTTPException(404, f"berth {body.berth_id} does not exist")
    camera = cameras.get_camera(session, body.camera_id)
    if camera is None:
        raise HTTPException(404, f"camera {body.camera_id} does not exist")
    if camera.berth_id != body.berth_id:
        raise _unprocessable(f"camera {body.camera_id} is at berth {camera.berth_id}, "
                             f"not at berth {body.berth_id}")
    vessel = vessels.get_vessel(session, body.vessel_id)
    if vessel is None:
        raise HTTPException(404, f"vessel {body.vessel_id} does not exist")
    if cameras.active_calibration(session, camera.id) is None:
        raise _unprocessable(f"camera {camera.id} has no active calibration: add one first")
    running = _live_on_camera(session, camera.id)
    if running is not None:
        raise HTTPException(409, f"camera {camera.id} already streams as source {running.id}: "
                                 "stop it first")
    doc = _checked_document(body, vessel.vessel_json)
    url, login = _stream_url(body, camera.stream_url)
    if login is not None:
        cameras.set_credentials(session, camera.id, login.username, login.password)
    spec = sources.SourceSpec(kind="stream", berth_id=body.berth_id, camera_id=camera.id,
                              vessel_id=vessel.id, uri=url, name=body.name, seed=doc, fps=body.fps)
    source = sources.create_source(session, spec)
    sources.set_source_status(session, source.id, "live")
    # Committed here, not at the end of the request: the manager is woken to start it now.
    session.commit()
    _wake(request)
    return _out(source)


def _wake(request: Request) -> None:
    manager: StreamManager | None = getattr(request.app.state, "stream_manager", None)
    if manager is not None:
        manager.wake()


def _stream(session: SessionDep, stream_id: int) -> Source:
    source = sources.get_source(session, stream_id)
    if source is None or source.kind != "stream":
        raise HTTPException(404, f"stream {stream_id} does not exist")
    return source


@router.get("", response_model=list[StreamOut])
def list_streams(session: SessionDep, principal: ViewerDep,
                 berth_id: int | None = None) -> list[StreamOut]:
    """Stream sources (of one berth, or all), newest first."""
    return [_out(s) for s in sources.list_sources(session, berth_id) if s.kind == "stream"]


@router.get("/{stream_id}", response_model=StreamOut)
def get_stream(stream_id: int, session: SessionDep, principal: ViewerDep) -> StreamOut:
    """One stream source."""
    return _out(_stream(session, stream_id))


@router.post("/{stream_id}/stop", response_model=StreamOut)
def stop_stream(stream_id: int, session: SessionDep, request: Request,
                principal: OperatorDep) -> StreamOut:
    """Stop a stream (its last samples are still written). Stopping twice is harmless."""
    source = _stream(session, stream_id)
    if source.status == "live":
        sources.set_source_status(session, source.id, "stopped")
        session.commit()
        _wake(request)
    return _out(source)


@router.get("/{stream_id}/health")
def stream_health(stream_id: int, session: SessionDep, request: Request,
                  principal: ViewerDep) -> dict[str, Any]:
    """Figures of a stream: ``state``, ``fps_nominal``, ``fps_in``, ``fps_measured`` (frames/s),
    ``frames_in``, ``frames_measured``, ``frames_dropped``, ``frames_no_signal``,
    ``reconnects``, ``watchdog_restarts``, ``latency_p50_ms``, ``latency_p99_ms`` (capture to
    publication), ``last_frame_utc_s``, ``last_error``, ``rows_written``, ``rows_pending``.

    ``state`` is "not running" while no stream process reports it (just started, or no
    ``vesselmotion streams run`` process with Redis)."""
    source = _stream(session, stream_id)
    health = app_channel(request.app).get_state(health_key(source.id))
    if health is None:
        health = {"state": "not running" if source.status == "live" else source.status,
                  "source_id": source.id}
    return {**health, "status": source.status}
