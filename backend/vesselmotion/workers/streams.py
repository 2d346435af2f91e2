"""The live-stream consumers: one supervised stream per live source, reconciled with the DB.

Where they run
--------------
A :class:`StreamManager` runs every stream source whose status is ``live``, one
:class:`~vesselmotion.ingest.stream_supervisor.StreamSupervisor` (three threads) each. It
looks at the database every ``poll_s`` seconds (and at once when woken): new live sources
are started, sources set to ``stopped`` are stopped, and on start it resumes every source
that is still ``live`` — so streams come back after a restart. Starting and stopping is
therefore only a status change in the database (the API does it).

- **Embedded** (no ``VM_REDIS_URL``): the live channel is in-process, so the manager runs
  inside the API server (``vesselmotion serve``), started by the streams router.
- **With Redis**: ``vesselmotion streams run`` processes run the manager; as many as
  wanted, on any machine. Each stream is held by one process through a lease in Redis
  (renewed every poll, ``lease_ttl_s``); a process that dies loses its leases and another
  one takes its streams over.

A resumed session keeps its zero and its frame numbers: the reference pose (fixed at the
session's first measured frame) is kept in the source's ``seed`` document under
``live_session``, the nominal rate in ``source.fps``, and numbering continues after the
last stored frame, the down time becoming ``no_signal`` rows. The ``seed`` document of a
stream source is a seed.json document (when the stream was started with a seed) plus
``viewing_side`` (for unaided detection) and ``live_session``.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from ..db.repositories import cameras, samples, sources, vessels
from ..db.session import session_scope
from ..errors import VesselMotionError
from ..formats.camera import camera_from_dict
from ..formats.seed import seed_from_dict
from ..formats.vessel import vessel_from_dict
from ..ingest.live_measure import LiveMeasurer, LiveSetup
from ..ingest.stream import Credentials, LiveStream, StreamOptions, redact
from ..ingest.stream_parts import Gap, Row
from ..ingest.stream_supervisor import StreamSession, StreamSupervisor, SupervisorConfig
from ..live.channel import LiveChannel
from ..live.messages import gap_message, health_message, sample_message
from ..vision.detect_cuboid import DetectConfig, LabellingConfig
from .alarms import LiveAlarms

__all__ = ["ManagerConfig", "StreamManager", "StreamSetupError", "health_key", "SESSION_KEY"]

log = logging.getLogger(__name__)

SESSION_KEY = "live_session"
_FINAL_STATE_TTL_S = 7 * 24 * 3600.0


class StreamSetupError(VesselMotionError):
    """A stream source cannot be started (no calibration, a bad vessel or seed...)."""


def health_key(source_id: int) -> str:
    """The channel state name of a stream's health."""
    return f"stream:{source_id}:health"


@dataclass(frozen=True)
class ManagerConfig:
    """How the manager runs its streams (seconds)."""

    poll_s: float = 1.0
    lease_ttl_s: float = 10.0
    health_ttl_s: float = 10.0
    max_streams: int = 16
    stream: StreamOptions = field(default_factory=StreamOptions)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)


class _Sink:
    """Samples of one source into the database (batches) and onto the live channel."""

    def __init__(self, sessions: sessionmaker[Session], channel: LiveChannel, source_id: int,
                 berth_id: int, alarms: LiveAlarms) -> None:
        self._sessions, self._channel, self._alarms = sessions, channel, alarms
        self.source_id, self.berth_id = source_id, berth_id
        self._session_fields: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._publish_failures = 0

    def publish(self, row: Row) -> None:
        self._send(sample_message(self.source_id, self.berth_id, row), keep_t_s=row[1])

    def publish_gap(self, gap: Gap) -> None:
        self._send(gap_message(self.source_id, self.berth_id, gap))

    def _send(self, message: dict[str, Any], keep_t_s: float | None = None) -> None:
        try:
            self._channel.publish(self.berth_id, message, keep_t_s=keep_t_s)
        except Exception as err:  # noqa: BLE001 - the database still gets every row
            self._publish_failures += 1
            if self._publish_failures in (1, 100) or self._publish_failures % 10_000 == 0:
                log.warning("stream %d: publishing failed %d times: %s", self.source_id,
                            self._publish_failures, err)

    def save_session(self, **fields: Any) -> None:
        with self._lock:
            self._session_fields.update(fields)

    def write(self, rows: list[Row]) -> None:
        with self._lock:
            fields = dict(self._session_fields)
        with session_scope(self._sessions) as session:
            samples.insert_samples(session, self.source_id, rows)
            if fields:
                _store_session(session, self.source_id, fields)
        with self._lock:
            for key in fields:
                if self._session_fields.get(key) is fields[key]:
                    del self._session_fields[key]
        try:  # the stored rows are judged; a failure there must not make the rows be re-sent
            self._alarms.push(self.source_id, self.berth_id, rows)
        except Exception:  # noqa: BLE001
            log.exception("stream %d: alarms not judged on %d rows", self.source_id, len(rows))


def _store_session(session: Session, source_id: int, fields: dict[str, Any]) -> None:
    source = sources.get_source(session, source_id)
    if source is None:
        return
    if fields.get("fps") and not source.fps:
        source.fps = float(fields["fps"])
    if fields.get("reference") is not None:
        doc = dict(source.seed or {})
        doc[SESSION_KEY] = {**doc.get(SESSION_KEY, {}),
                            "reference_T_cam_from_vessel": np.asarray(fields["reference"]).tolist()}
        source.seed = doc  # a new object: the JSON column sees the change


@dataclass(frozen=True)
class _Plan:
    """Everything a stream needs, read from the database in one go."""

    source_id: int
    berth_id: int
    url: str
    credentials: Credentials | None
    setup: LiveSetup
    reference: np.ndarray | None
    fps: float | None
    resume: tuple[int, float] | None


def load_plan(session: Session, source_id: int) -> _Plan:
    """Read a stream source with its camera calibration, vessel, seed, log-in and session.

    Raises
    ------
    StreamSetupError
        What is missing or wrong, in words (no active calibration, a bad seed...).
    """
    source = sources.get_source(session, source_id)
    if source is None or source.kind != "stream":
        raise StreamSetupError(f"source {source_id} is not a stream source")
    calibration = cameras.active_calibration(session, source.camera_id)
    if calibration is None:
        raise StreamSetupError(f"camera {source.camera_id} has no active calibration: add one")
    vessel_row = vessels.get_vessel(session, source.vessel_id)
    doc = dict(source.seed or {})
    try:
        camera = camera_from_dict(calibration.camera_json, f"camera {source.camera_id}")
        vessel = vessel_from_dict(vessel_row.vessel_json, f"vessel {source.vessel_id}")
        seed = seed_from_dict(doc, "the stream's seed", vessel) if "targets" in doc else None
        detect = DetectConfig(labelling=LabellingConfig(viewing_side=doc.get("viewing_side") or ()))
        setup = LiveSetup(camera, vessel, None if seed is None else seed.targets, detect)
    except (VesselMotionError, ValueError) as err:
        raise StreamSetupError(f"stream {source_id} cannot be set up: {err}") from None
    login = cameras.get_credentials(session, source.camera_id)
    credentials = (Credentials(login.username, login.password or "")
                   if login is not None and login.username else None)
    reference = doc.get(SESSION_KEY, {}).get("reference_T_cam_from_vessel")
    return _Plan(source.id, source.berth_id, source.uri, credentials, setup,
                 None if reference is None else np.asarray(reference, dtype=float),
                 source.fps, _last_frame(session, source.id))


def _last_frame(session: Session, source_id: int) -> tuple[int, float] | None:
    span = samples.time_span(session, source_id)
    if span is None:
        return None
    tail = samples.samples_in_range(session, source_id, t0_s=span[1])
    return int(tail.frame.max()), float(span[1])


@dataclass
class _Running:
    plan: _Plan
    supervisor: StreamSupervisor
    thread: threading.Thread
    stop: threading.Event


class StreamManager:
    """Runs the live stream sources (see the module docstring).

    Parameters
    ----------
    sessions : sessionmaker
    channel : LiveChannel
        Where samples, gaps and health go; also holds the leases.
    config : ManagerConfig
    """

    def __init__(self, sessions: sessionmaker[Session], channel: LiveChannel,
                 config: ManagerConfig = ManagerConfig(), alarms: LiveAlarms | None = None) -> None:
        self._sessions, self._channel, self.config = sessions, channel, config
        self.alarms = alarms if alarms is not None else LiveAlarms(sessions, channel)
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self._running: dict[int, _Running] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._ops = threading.Lock()  # starting and stopping streams: one at a time
        self._last_problem: str | None = None

    @property
    def running(self) -> list[int]:
        """Ids of the sources this manager runs now."""
        return sorted(self._running)

    def start(self) -> None:
        """Reconcile in a background thread until :meth:`stop`."""
        self._thread = threading.Thread(target=self._loop, name="vm-streams", daemon=True)
        self._thread.start()

    def wake(self) -> None:
        """Reconcile now (a stream was started or stopped)."""
        self._wake.set()

    def stop(self) -> None:
        """Stop every stream (their last rows are written) and the manager."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            # A look at an unreachable database may hang for its connect timeout; the
            # thread does nothing more once it sees the stop flag, so no need to wait it out.
            self._thread.join(self.config.poll_s + 2.0)
        with self._ops:
            for source_id in list(self._running):
                self._stop_stream(source_id, "stopped")

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.reconcile()
                self.alarms.tick()
                self._last_problem = None
            except Exception as err:  # noqa: BLE001 - the manager outlives a database hiccup
                problem = f"{type(err).__name__}: {' '.join(str(err).split())[:300]}"
                if problem != self._last_problem:
                    log.warning("live streams: cannot reconcile with the database: %s", problem)
                self._last_problem = problem
            self._wake.wait(self.config.poll_s)
            self._wake.clear()

    def reconcile(self) -> None:
        """Start, keep or stop streams so that this manager runs its share of the live ones."""
        with session_scope(self._sessions) as session:
            live = {s.id for s in sources.list_sources(session) if s.kind == "stream" and s.status == "live"}
        with self._ops:
            if not self._stop.is_set():
                self._apply(live)

    def _apply(self, live: set[int]) -> None:
        for source_id, run in list(self._running.items()):
            if not run.thread.is_alive():
                self._stop_stream(source_id, "failed")
            elif source_id not in live:
                self._stop_stream(source_id, "stopped")
            elif not self._channel.acquire_lease(_lease(source_id), self.owner, self.config.lease_ttl_s):
                log.warning("stream %d: lease lost to another process; stopping here", source_id)
                self._stop_stream(source_id, None)
        for source_id in sorted(live - set(self._running)):
            if len(self._running) >= self.config.max_streams:
                break
            if self._channel.acquire_lease(_lease(source_id), self.owner, self.config.lease_ttl_s):
                self._start_stream(source_id)
        for run in self._running.values():
            self._report(run.plan, run.supervisor.health().as_dict(), self.config.health_ttl_s)

    def _start_stream(self, source_id: int) -> None:
        try:
            with session_scope(self._sessions) as session:
                plan = load_plan(session, source_id)
        except StreamSetupError as err:
            log.error("%s", err)
            self._fail(source_id, str(err))
            return
        sink = _Sink(self._sessions, self._channel, plan.source_id, plan.berth_id, self.alarms)
        measurer = LiveMeasurer(plan.setup, plan.reference,
                                on_reference=lambda T: sink.save_session(reference=T))
        options = self.config.stream
        session = StreamSession(f"stream {source_id}", plan.fps, plan.resume)
        supervisor = StreamSupervisor(lambda: LiveStream(plan.url, plan.credentials, options),
                                      measurer, sink, self.config.supervisor, session)
        stop = threading.Event()
        thread = threading.Thread(target=supervisor.run, args=(stop,), name=f"vm-stream-{source_id}",
                                  daemon=True)
        self._running[source_id] = _Running(plan, supervisor, thread, stop)
        thread.start()
        log.info("stream %d started (%s)", source_id, redact(plan.url))

    def _stop_stream(self, source_id: int, final_status: str | None) -> None:
        """Stop a running stream; ``final_status`` "failed" marks the source failed."""
        run = self._running.pop(source_id)
        run.stop.set()
        run.thread.join(self.config.supervisor.batch_s + 15.0)
        # A stream that moved to another process is judged there; one that stopped here
        # leaves its berth to time out to no_data.
        self.alarms.source_stopped(source_id, moved=final_status is None)
        health = run.supervisor.health().as_dict()
        if final_status == "failed" or health["state"] == "failed":
            self._fail(source_id, health.get("last_error") or "the stream stopped", health)
            return
        self._report(run.plan, health, _FINAL_STATE_TTL_S)
        self._channel.release_lease(_lease(source_id), self.owner)
        log.info("stream %d stopped", source_id)

    def _fail(self, source_id: int, error: str, health: dict[str, Any] | None = None) -> None:
        with session_scope(self._sessions) as session:
            source = sources.get_source(session, source_id)
            if source is not None and source.status == "live":
                sources.set_source_status(session, source_id, "failed")
        state = {**(health or {}), "state": "failed", "last_error": error, "source_id": source_id,
                 "owner": self.owner}
        self._channel.put_state(health_key(source_id), state, _FINAL_STATE_TTL_S)
        self._channel.release_lease(_lease(source_id), self.owner)

    def _report(self, plan: _Plan, health: dict[str, Any], ttl_s: float) -> None:
        state = {**health, "source_id": plan.source_id, "owner": self.owner}
        self._channel.put_state(health_key(plan.source_id), state, ttl_s)
        try:
            self._channel.publish(plan.berth_id, health_message(plan.source_id, plan.berth_id, health))
        except Exception as err:  # noqa: BLE001 - health on the channel is best effort
            log.debug("stream %d: health not published: %s", plan.source_id, err)


def _lease(source_id: int) -> str:
    return f"stream:{source_id}"
