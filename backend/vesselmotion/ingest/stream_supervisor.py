"""A supervised live stream: connect, measure every frame in real time, never stop for long.

Threads of one stream:

- a **reader** per connection decodes frames, numbers them (``stream_parts.FrameNumberer``)
  and puts them in a bounded queue that drops the *oldest* frame when full (the frame is
  kept as a ``dropped`` row and counted); it ends when the stream ends or fails;
- the **measuring** thread (:meth:`StreamSupervisor.run`) takes frames from the queue,
  measures them, publishes each sample at once and hands rows to the batch writer; between
  frames it supervises the connection:

  * a connection that ended or failed is replaced after an exponential back-off
    (``backoff_initial_s`` doubling up to ``backoff_max_s``; a connection that streamed
    for ``backoff_stable_s`` resets it). An FFmpeg client whose server died ends without an
    error, so every end counts as a drop;
  * the **watchdog**: a connection that delivered no frame for ``watchdog_s``
    (``watchdog_connect_s`` before its first frame) is abandoned and replaced. Its reader
    cannot be interrupted inside FFmpeg; it exits at its own read timeout and its frames
    are ignored from the moment it was abandoned;
- the **writer** (``stream_parts.BatchWriter``) writes rows every ``batch_s``.

The time the stream was down becomes ``no_signal`` rows (the numbering rules and the row
density are in :mod:`vesselmotion.ingest.stream_parts`). Latency is measured from the
frame's capture time to the return of the sample's publication. Nothing here knows about
databases or channels: the caller gives a :class:`SampleSink`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from ..errors import VesselMotionError
from .live_measure import LiveMeasurement, LiveMeasurer
from .stream import LiveFrame, LiveStream, redact
from .stream_parts import (DROPPED, Backoff, BatchWriter, DropOldestQueue, FrameNumberer, Gap,
                           LatencyStats, RateMeter, Row, empty_row, gap_rows)

__all__ = ["SupervisorConfig", "StreamSession", "SampleSink", "StreamHealth", "StreamSupervisor",
           "DEFAULT_FPS", "MEASURE_ERROR"]

log = logging.getLogger(__name__)

#: Frame rate assumed when neither the source nor the stream states one (MJPEG), frames/s.
DEFAULT_FPS = 25.0
#: Status of a frame whose measurement raised an unexpected error (logged).
MEASURE_ERROR = "measure_error"
_POLL_S = 0.05


@dataclass(frozen=True)
class SupervisorConfig:
    """Supervision parameters (seconds unless named otherwise); see the module docstring."""

    queue_frames: int = 8
    backoff_initial_s: float = 0.5
    backoff_max_s: float = 30.0
    backoff_stable_s: float = 10.0
    watchdog_s: float = 5.0
    watchdog_connect_s: float = 15.0
    batch_s: float = 1.0
    gap_per_frame_limit_s: float = 600.0
    max_pending_rows: int = 90_000
    latency_window: int = 1500
    rate_window_s: float = 5.0

    def __post_init__(self) -> None:
        if self.queue_frames < 1 or self.latency_window < 1 or self.max_pending_rows < 1:
            raise ValueError("queue_frames, latency_window and max_pending_rows must be >= 1")
        for name in ("watchdog_s", "watchdog_connect_s", "batch_s", "rate_window_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 s, got {getattr(self, name)}")


@dataclass(frozen=True)
class StreamSession:
    """Who a stream is and where its session stands.

    Attributes
    ----------
    name : str
        How log messages name it ("stream 3").
    fps : float or None
        The source's nominal rate, frames/s (None: the stream's, else DEFAULT_FPS).
    last_frame : (int, float) or None
        ``(frame, t_s)`` of the last row stored before, when a session is resumed.
    """

    name: str = "stream"
    fps: float | None = None
    last_frame: tuple[int, float] | None = None


class SampleSink(Protocol):
    """Where a stream's results go (the service gives one; tests give lists)."""

    def publish(self, row: Row) -> None:
        """A measured frame's row, at once (measuring thread: must be quick)."""

    def publish_gap(self, gap: Gap) -> None:
        """Frames that never arrived (measuring thread)."""

    def write(self, rows: list[Row]) -> None:
        """Store a batch (writer thread); raise to have it retried."""

    def save_session(self, **fields: Any) -> None:
        """Keep session facts (``fps``, ``reference``) for a resumed session (quick)."""


@dataclass(frozen=True)
class StreamHealth:
    """A stream's state and figures (rates in frames/s, latency in ms, times POSIX s)."""

    state: str
    fps_nominal: float | None
    fps_in: float
    fps_measured: float
    frames_in: int
    frames_measured: int
    frames_dropped: int
    frames_no_signal: int
    reconnects: int
    watchdog_restarts: int
    latency_p50_ms: float | None
    latency_p99_ms: float | None
    last_frame_utc_s: float | None
    last_error: str | None
    rows_written: int
    rows_pending: int
    rows_discarded: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class _Connection:
    """One connection's bookkeeping, shared by its reader and the measuring thread."""

    def __init__(self, generation: int, started_s: float) -> None:
        self.generation = generation
        self.started_s = started_s  # monotonic
        self.first_frame_s: float | None = None
        self.last_frame_s: float | None = None
        self.frames = 0
        self.abandoned = False
        self.ended = threading.Event()
        self.error: str | None = None


class StreamSupervisor:
    """Runs one live stream until stopped (see the module docstring).

    Parameters
    ----------
    open_stream : callable () -> LiveStream
        Makes a new, unopened connection.
    measurer : LiveMeasurer
    sink : SampleSink
    config : SupervisorConfig
    session : StreamSession
        Its name in messages, nominal rate and, when resumed, the last frame stored before.
    """

    def __init__(self, open_stream: Callable[[], LiveStream], measurer: LiveMeasurer,
                 sink: SampleSink, config: SupervisorConfig = SupervisorConfig(),
                 session: StreamSession = StreamSession()) -> None:
        self._open_stream, self._measurer, self._sink, self.config = open_stream, measurer, sink, config
        self.name = session.name
        self._fps, self._resume = session.fps, session.last_frame
        self._numberer: FrameNumberer | None = None
        self._queue = DropOldestQueue(config.queue_frames)
        self._marks: list[tuple[str, Any]] = []
        self._lock = threading.Lock()
        self._writer = BatchWriter(sink.write, config.batch_s, config.max_pending_rows, redact)
        self._backoff = Backoff(config.backoff_initial_s, config.backoff_max_s)
        self._rate_in, self._rate_measured = RateMeter(config.rate_window_s), RateMeter(config.rate_window_s)
        self._latency = LatencyStats(config.latency_window)
        self._conn: _Connection | None = None
        self._generation = 0
        self._next_attempt_s = 0.0
        self._measured_generation = -1
        self._last_measured_index: int | None = None
        self._state = "connecting"
        self._counts = dict(frames_in=0, frames_measured=0, frames_no_signal=0, reconnects=0,
                            watchdog_restarts=0)
        self.last_error: str | None = None
        self._measure_errors = 0

    # ----------------------------------------------------------------- running
    def run(self, stop: threading.Event) -> None:
        """Supervise and measure until ``stop`` is set (or a frame cannot ever be measured)."""
        self._writer.start()
        try:
            while not stop.is_set():
                self._supervise(time.monotonic())
                item = self._queue.get(_POLL_S)
                self._drain_marks()
                if item is not None:
                    self._process(*item)
        except VesselMotionError as err:
            # Frames of the wrong size for the calibration: no retry can help.
            self._state, self.last_error = "failed", str(err)
            log.error("%s stopped: %s", self.name, err)
        finally:
            if self._conn is not None:
                self._conn.abandoned = True
            self._drain_marks()
            self._writer.stop()
            if self._state != "failed":
                self._state = "stopped"

    def _supervise(self, now_s: float) -> None:
        conn = self._conn
        if conn is None:
            if now_s >= self._next_attempt_s:
                self._connect(now_s)
        elif conn.ended.is_set():
            self._retry_later(conn, now_s, conn.error or "the stream ended")
        elif self._stuck(conn, now_s):
            conn.abandoned = True
            self._counts["watchdog_restarts"] += 1
            self._retry_later(conn, now_s, f"watchdog: no frame for "
                                           f"{now_s - (conn.last_frame_s or conn.started_s):.1f} s")

    def _stuck(self, conn: _Connection, now_s: float) -> bool:
        if conn.last_frame_s is None:
            return now_s - conn.started_s > self.config.watchdog_connect_s
        return now_s - conn.last_frame_s > self.config.watchdog_s

    def _connect(self, now_s: float) -> None:
        if self._generation > 0:
            self._counts["reconnects"] += 1
        self._generation += 1
        conn = _Connection(self._generation, now_s)
        self._conn = conn
        self._state = "connecting" if self._generation == 1 else "reconnecting"
        threading.Thread(target=self._read, args=(conn,), name=f"vm-stream-read-{conn.generation}",
                         daemon=True).start()

    def _retry_later(self, conn: _Connection, now_s: float, reason: str) -> None:
        self._conn = None
        if conn.first_frame_s is not None and (conn.last_frame_s or 0) - conn.first_frame_s \
                >= self.config.backoff_stable_s:
            self._backoff.reset()
        delay_s = self._backoff.next_delay_s()
        self._next_attempt_s = now_s + delay_s
        self._state, self.last_error = "reconnecting", reason
        log.warning("%s: %s; reconnecting in %.1f s", self.name, reason, delay_s)

    # ------------------------------------------------------------------ reader
    def _read(self, conn: _Connection) -> None:
        stream: LiveStream | None = None
        try:
            stream = self._open_stream()
            info = stream.open()
            self._ensure_numberer(info.fps_nominal)
            for frame in stream.frames():
                if conn.abandoned:
                    return
                self._accept(conn, frame)
            conn.error = f"{stream.redact(stream.url)}: the stream ended (camera or server closed it)"
        except VesselMotionError as err:  # VideoOpenError, StreamLost: already redacted
            conn.error = str(err)
        except Exception as err:  # noqa: BLE001 - a reader never takes the service down
            redact = stream.redact if stream is not None else str
            conn.error = redact(f"{type(err).__name__}: {err}")
            log.error("%s: unexpected error in the reader: %s", self.name, conn.error)
        finally:
            if stream is not None:
                stream.close()
            conn.ended.set()

    def _ensure_numberer(self, stream_fps: float) -> None:
        with self._lock:
            if self._numberer is not None:
                return
            fps = self._fps or (stream_fps if stream_fps > 0 else DEFAULT_FPS)
            last_index, last_t = self._resume if self._resume is not None else (None, None)
            self._numberer = FrameNumberer(fps, last_index, last_t)
        self._sink.save_session(fps=fps)

    def _accept(self, conn: _Connection, frame: LiveFrame) -> None:
        now_s = time.monotonic()
        with self._lock:
            if conn.abandoned:
                return
            assert self._numberer is not None
            index, gap = self._numberer.number(frame.captured_s, frame.pts_s, conn.frames == 0)
            conn.frames += 1
            conn.first_frame_s = conn.first_frame_s or now_s
            conn.last_frame_s = now_s
            self._counts["frames_in"] += 1
            if gap is not None:
                self._marks.append(("gap", gap))
        self._rate_in.tick(frame.received_s)
        if index is None:
            return  # a repeated timestamp: the same picture again
        dropped = self._queue.put((conn.generation, index, frame))
        if dropped is not None:
            with self._lock:
                self._marks.append(("dropped", dropped))

    # --------------------------------------------------------------- measuring
    def _drain_marks(self) -> None:
        with self._lock:
            marks, self._marks = self._marks, []
        fps = self._numberer.fps if self._numberer is not None else DEFAULT_FPS
        for kind, what in marks:
            if kind == "gap":
                self._writer.add(gap_rows(what, fps, self.config.gap_per_frame_limit_s))
                self._counts["frames_no_signal"] += what.n_frames
                self._sink.publish_gap(what)
            else:
                _, index, frame = what
                self._writer.add([empty_row(index, frame.captured_s, DROPPED)])

    def _process(self, generation: int, index: int, frame: LiveFrame) -> None:
        if generation != self._measured_generation or (
                self._last_measured_index is not None and index != self._last_measured_index + 1):
            self._measurer.discontinuity()
        self._measured_generation, self._last_measured_index = generation, index
        row = _row(index, frame.captured_s, self._measure(frame.image))
        self._sink.publish(row)
        self._latency.add(time.time() - frame.captured_s)
        self._writer.add([row])
        self._counts["frames_measured"] += 1
        self._rate_measured.tick(time.time())
        if self._conn is not None and self._conn.generation == generation:
            self._state = "streaming"

    def _measure(self, image) -> LiveMeasurement:  # noqa: ANN001 - ndarray
        try:
            return self._measurer.measure(image)
        except VesselMotionError:
            raise  # the stream cannot be measured at all (wrong frame size)
        except Exception as err:  # noqa: BLE001 - one bad frame must not end the stream
            self._measure_errors += 1
            if self._measure_errors in (1, 10, 100) or self._measure_errors % 1000 == 0:
                log.error("%s: measuring a frame failed (%d so far): %s: %s", self.name,
                          self._measure_errors, type(err).__name__, err)
            return LiveMeasurement(MEASURE_ERROR, None, float("nan"), 0)

    # ------------------------------------------------------------------ health
    def health(self) -> StreamHealth:
        """A snapshot of the stream's state and figures."""
        now = time.time()
        p50, p99 = self._latency.percentiles_ms()
        with self._lock:
            counts = dict(self._counts)
            fps = self._numberer.fps if self._numberer is not None else self._fps
            last_t = self._numberer.last_t_s if self._numberer is not None else None
        return StreamHealth(
            state=self._state, fps_nominal=fps, fps_in=round(self._rate_in.rate(now), 2),
            fps_measured=round(self._rate_measured.rate(now), 2), frames_in=counts["frames_in"],
            frames_measured=counts["frames_measured"], frames_dropped=self._queue.dropped,
            frames_no_signal=counts["frames_no_signal"], reconnects=counts["reconnects"],
            watchdog_restarts=counts["watchdog_restarts"], latency_p50_ms=p50, latency_p99_ms=p99,
            last_frame_utc_s=last_t, last_error=self.last_error or self._writer.last_error,
            rows_written=self._writer.rows_written, rows_pending=self._writer.rows_pending,
            rows_discarded=self._writer.rows_discarded)


def _row(index: int, t_s: float, m: LiveMeasurement) -> Row:
    if m.motions is None:
        # As in the motions file: a frame without a measurement has no figures at all.
        return empty_row(index, t_s, m.status)
    return (index, t_s, *(float(v) for v in m.motions), float(m.rms_px), int(m.n_points), m.status)
