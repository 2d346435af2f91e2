"""Building blocks of a supervised live stream: frame numbers and gaps, a drop-oldest queue,
exponential back-off, rate and latency meters, and the batch writer.

Frame numbers and gap rows
--------------------------
A live source's frames are numbered 0, 1, 2... from its first frame ever; a restarted
service continues from the last stored number. Within one connection the step between
two frames is read from the stream's timestamps (``round(Δpts · fps)``: 1 normally, more
when the camera or the network lost frames); across a reconnect from the capture times
(``max(1, round(Δt · fps))``); without timestamps (MJPEG, or the first frame of some RTSP
sessions) from the arrival times, where less than 2.5 frame intervals count as the next
frame (a late frame, not a lost one). MJPEG cameras state no rate: give the source's fps. The numbers skipped over
are **gap rows** with status ``no_signal`` (no picture arrived for that interval) and
empty motions: one row per expected frame interval at the nominal rate while the gap
lasts at most ``per_frame_limit_s`` (10 min by default), and one row per second for
longer outages (a week-long outage would otherwise be 15 million rows at 25 fps). Gap
rows are spread evenly between the frames on either side.

Rows are tuples in :data:`SAMPLE_FIELDS` order (the motion-samples table's), units of the
motions file: s, -, m, m, m, deg, deg, deg, px, -, -.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["SAMPLE_FIELDS", "NO_SIGNAL", "DROPPED", "Row", "Gap", "gap_rows", "empty_row",
           "FrameNumberer", "DropOldestQueue", "Backoff", "RateMeter", "LatencyStats",
           "BatchWriter"]

log = logging.getLogger(__name__)

SAMPLE_FIELDS = ("frame", "t_s", "surge", "sway", "heave", "roll", "pitch", "yaw", "rms_px",
                 "n_points", "status")
NO_SIGNAL = "no_signal"
DROPPED = "dropped"  # a frame that arrived but was dropped unmeasured (queue full)
Row = tuple[Any, ...]

# Beyond this many seconds a timestamp step within one connection is not believed (a
# camera restarting its RTP clock); the capture times decide instead.
_MAX_PTS_STEP_S = 60.0
# Within a connection, frames timed by their arrival are consecutive unless this many
# frame intervals passed: arrival jitter cannot tell a late frame from one lost frame.
_LATE_NOT_LOST = 2.5


def empty_row(index: int, t_s: float, status: str) -> Row:
    """A row without a measurement (NULL motions, rms and 0 points)."""
    return (int(index), float(t_s), None, None, None, None, None, None, None, 0, status)


@dataclass(frozen=True)
class Gap:
    """Frames ``first_index .. first_index + n_frames - 1`` that never arrived, between the
    frames captured at ``t_before_s`` and ``t_after_s`` (POSIX seconds)."""

    first_index: int
    n_frames: int
    t_before_s: float
    t_after_s: float

    @property
    def duration_s(self) -> float:
        return self.t_after_s - self.t_before_s


def gap_rows(gap: Gap, fps: float, per_frame_limit_s: float = 600.0) -> list[Row]:
    """``no_signal`` rows for a gap (see the module docstring for the two densities).

    Returns
    -------
    list of Row
        Empty when ``gap.n_frames`` is 0.
    """
    n = gap.n_frames
    if n <= 0:
        return []
    step_s = gap.duration_s / (n + 1)
    if n / fps <= per_frame_limit_s:
        return [empty_row(gap.first_index + k, gap.t_before_s + (k + 1) * step_s, NO_SIGNAL)
                for k in range(n)]
    per_second = max(1, round(fps))
    return [empty_row(gap.first_index + k, gap.t_before_s + (k + 1) * step_s, NO_SIGNAL)
            for k in range(per_second - 1, n, per_second)]


class FrameNumberer:
    """Numbers the frames of one live source across connections (module docstring).

    Parameters
    ----------
    fps : float
        Nominal frame rate, frames/s (> 0).
    last_index, last_t_s : int and float, optional
        The last frame stored before (a resumed source): numbering continues after it.
    """

    def __init__(self, fps: float, last_index: int | None = None,
                 last_t_s: float | None = None) -> None:
        if not (fps > 0 and math.isfinite(fps)):
            raise ValueError(f"fps must be a finite number > 0, got {fps}")
        if (last_index is None) != (last_t_s is None):
            raise ValueError("give both last_index and last_t_s, or neither")
        self.fps = float(fps)
        self.last_index = last_index
        self.last_t_s = last_t_s
        self._last_pts: float | None = None

    def number(self, captured_s: float, pts_s: float | None,
               new_connection: bool) -> tuple[int | None, Gap | None]:
        """The index of a frame and the gap before it; ``(None, None)`` for a repeated timestamp."""
        if self.last_index is None or self.last_t_s is None:
            index, gap = 0, None
        else:
            steps = self._steps(captured_s, pts_s, new_connection)
            if steps is None:
                return None, None
            index = self.last_index + steps
            gap = (Gap(self.last_index + 1, steps - 1, self.last_t_s, captured_s)
                   if steps > 1 else None)
        self.last_index, self.last_t_s, self._last_pts = index, captured_s, pts_s
        return index, gap

    def _steps(self, captured_s: float, pts_s: float | None, new_connection: bool) -> int | None:
        if not new_connection and pts_s is not None and self._last_pts is not None:
            steps = round((pts_s - self._last_pts) * self.fps)
            if steps == 0:
                return None
            if 0 < steps <= _MAX_PTS_STEP_S * self.fps:
                return steps
        assert self.last_t_s is not None
        intervals = (captured_s - self.last_t_s) * self.fps
        if not new_connection and intervals < _LATE_NOT_LOST:
            return 1  # arrival times: a late frame, not a lost one
        return max(1, round(intervals))


class DropOldestQueue:
    """A bounded FIFO: putting into a full queue drops (and returns) the oldest item."""

    def __init__(self, maxsize: int) -> None:
        if maxsize < 1:
            raise ValueError(f"maxsize must be >= 1, got {maxsize}")
        self._items: collections.deque = collections.deque()
        self._maxsize = maxsize
        self._ready = threading.Condition()
        self.dropped = 0

    def put(self, item: Any) -> Any | None:
        """Append ``item``; the item dropped to make room, or None."""
        with self._ready:
            dropped = None
            if len(self._items) >= self._maxsize:
                dropped = self._items.popleft()
                self.dropped += 1
            self._items.append(item)
            self._ready.notify()
            return dropped

    def get(self, timeout_s: float) -> Any | None:
        """The oldest item, waiting up to ``timeout_s``; None when none came."""
        with self._ready:
            if not self._items:
                self._ready.wait(timeout_s)
            return self._items.popleft() if self._items else None

    def __len__(self) -> int:
        with self._ready:
            return len(self._items)


class Backoff:
    """Delays ``initial_s · factor^k`` (k consecutive failures), at most ``max_s``."""

    def __init__(self, initial_s: float = 0.5, max_s: float = 30.0, factor: float = 2.0) -> None:
        if not (0 < initial_s <= max_s and factor >= 1):
            raise ValueError(f"need 0 < initial_s <= max_s and factor >= 1, got {initial_s}, "
                             f"{max_s}, {factor}")
        self.initial_s, self.max_s, self.factor = initial_s, max_s, factor
        self.failures = 0

    def next_delay_s(self) -> float:
        """The wait before the next attempt; counts one more failure."""
        delay = min(self.max_s, self.initial_s * self.factor ** self.failures)
        self.failures += 1
        return delay

    def reset(self) -> None:
        """A healthy connection: the next failure waits ``initial_s`` again."""
        self.failures = 0


class RateMeter:
    """Events per second over the last ``window_s`` seconds (thread-safe)."""

    def __init__(self, window_s: float = 5.0) -> None:
        self.window_s = window_s
        self._times: collections.deque[float] = collections.deque()
        self._lock = threading.Lock()

    def tick(self, now_s: float) -> None:
        """Count one event at ``now_s`` (seconds, any clock used consistently)."""
        with self._lock:
            self._times.append(now_s)
            self._trim(now_s)

    def rate(self, now_s: float) -> float:
        """Events/s: (n - 1) over the span of the window's events, 0 with fewer than 2."""
        with self._lock:
            self._trim(now_s)
            if len(self._times) < 2:
                return 0.0
            span = self._times[-1] - self._times[0]
            return (len(self._times) - 1) / span if span > 0 else 0.0

    def _trim(self, now_s: float) -> None:
        while self._times and self._times[0] < now_s - self.window_s:
            self._times.popleft()


class LatencyStats:
    """The last ``maxlen`` latencies (seconds) and their percentiles (thread-safe)."""

    def __init__(self, maxlen: int = 1500) -> None:
        self._values = np.zeros(maxlen)
        self._n = 0
        self._lock = threading.Lock()

    def add(self, latency_s: float) -> None:
        """Record one latency, seconds."""
        with self._lock:
            self._values[self._n % self._values.size] = latency_s
            self._n += 1

    @property
    def count(self) -> int:
        """Latencies recorded in all (not only those kept)."""
        return self._n

    def percentiles_ms(self, q: tuple[float, ...] = (50.0, 99.0)) -> tuple[float | None, ...]:
        """Percentiles of the kept latencies in milliseconds; None for each when there are none."""
        with self._lock:
            kept = self._values[: min(self._n, self._values.size)].copy()
        if kept.size == 0:
            return tuple(None for _ in q)
        return tuple(float(v) * 1000.0 for v in np.percentile(kept, q))


class BatchWriter:
    """Collects rows and hands them to ``write`` every ``interval_s`` from its own thread.

    A failing ``write`` (database unreachable, locked) keeps the rows for the next round;
    beyond ``max_pending`` rows the oldest are discarded and counted, so memory stays
    bounded during a long outage. Errors are logged through ``redact`` first.
    """

    def __init__(self, write: Callable[[list[Row]], None], interval_s: float = 1.0,
                 max_pending: int = 90_000, redact: Callable[[str], str] = str) -> None:
        self._write, self.interval_s, self.max_pending = write, interval_s, max_pending
        self._redact = redact
        self._pending: list[Row] = []
        self._lock = threading.Lock()
        self._flush_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.rows_written = 0
        self.rows_discarded = 0
        self.last_error: str | None = None

    def add(self, rows: list[Row]) -> None:
        """Queue rows for the next write."""
        self._insert(rows, front=False)

    def _insert(self, rows: list[Row], front: bool) -> None:
        with self._lock:
            at = 0 if front else len(self._pending)
            self._pending[at:at] = rows
            excess = len(self._pending) - self.max_pending
            if excess > 0:
                del self._pending[:excess]  # the oldest go first
                self.rows_discarded += excess

    @property
    def rows_pending(self) -> int:
        with self._lock:
            return len(self._pending)

    def start(self, name: str = "vm-stream-writer") -> None:
        """Write every ``interval_s`` in a background thread until :meth:`stop`."""
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            self.flush()

    def flush(self) -> bool:
        """Write what is pending now; False when the write failed (rows kept)."""
        with self._flush_lock:
            with self._lock:
                batch, self._pending = self._pending, []
            if not batch:
                return True
            try:
                self._write(batch)
            except Exception as err:  # noqa: BLE001 - any failure is retried next round
                self.last_error = self._redact(f"{type(err).__name__}: {err}")[:500]
                log.warning("writing %d samples failed (kept for the next attempt): %s",
                            len(batch), self.last_error)
                self._insert(batch, front=True)  # back before the rows added meanwhile
                return False
            self.rows_written += len(batch)
            self.last_error = None
            return True

    def stop(self, timeout_s: float = 10.0) -> None:
        """Stop the thread, then write what is left (retrying until ``timeout_s``)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        deadline = time.monotonic() + timeout_s
        while not self.flush() and time.monotonic() < deadline:
            time.sleep(min(self.interval_s, 0.5))
