"""The supervised stream: drops, back-off, a killed and a hung RTSP server (real, on loopback)."""

from __future__ import annotations

import threading
import time
from collections import Counter

import numpy as np
import pytest
from rtsp_server import RtspServer, loop_clip, require_gstreamer, truth_offset

from vesselmotion.errors import TrackingError, VideoOpenError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.live_measure import LiveMeasurement, LiveMeasurer, LiveSetup
from vesselmotion.ingest.stream import LiveFrame, LiveStream, StreamInfo, StreamOptions
from vesselmotion.ingest.stream_supervisor import StreamSupervisor, SupervisorConfig


class ListSink:
    """Keeps everything the supervisor hands out."""

    def __init__(self) -> None:
        self.published, self.rows, self.gaps, self.session = [], [], [], {}
        self.lock = threading.Lock()

    def publish(self, row):
        self.published.append(row)

    def publish_gap(self, gap):
        self.gaps.append(gap)

    def write(self, rows):
        with self.lock:
            self.rows.extend(rows)

    def save_session(self, **fields):
        self.session.update(fields)

    def by_frame(self) -> list[tuple]:
        with self.lock:
            return sorted(self.rows)


class FakeStream:
    """A camera that sends ``n`` frames (40 ms apart in pts) as fast as it can, then ends."""

    url = "rtsp://cam.invalid/x"

    def __init__(self, n: int, size=(8, 6), fail: bool = False, opened: list | None = None) -> None:
        self.n, self.size, self.fail, self.opened = n, size, fail, opened

    def redact(self, text):
        return text

    def open(self):
        if self.opened is not None:
            self.opened.append(time.monotonic())
        if self.fail:
            raise VideoOpenError(f"{self.url}: cannot open the stream (Connection refused)")
        return StreamInfo(self.size[0], self.size[1], 25.0, "h264", "pts")

    def frames(self):
        t0 = time.time()
        for k in range(self.n):
            yield LiveFrame(np.zeros(self.size[::-1], np.uint8), t0 + 0.04 * k, time.time(), 0.04 * k)

    def close(self):
        pass


class SlowMeasurer:
    """Takes ``delay_s`` per frame; every frame measured is 'ok' with zero motions."""

    def __init__(self, delay_s: float) -> None:
        self.delay_s, self.discontinuities = delay_s, 0

    def discontinuity(self):
        self.discontinuities += 1

    def measure(self, image):
        time.sleep(self.delay_s)
        return LiveMeasurement("ok", np.zeros(6), 0.1, 8)


def _run(supervisor: StreamSupervisor, seconds: float) -> None:
    stop = threading.Event()
    thread = threading.Thread(target=supervisor.run, args=(stop,))
    thread.start()
    time.sleep(seconds)
    stop.set()
    thread.join(15)
    assert not thread.is_alive()


def test_a_slow_measurer_drops_the_oldest_frames_and_each_frame_gets_one_row():
    sink = ListSink()
    config = SupervisorConfig(queue_frames=2, batch_s=0.05, backoff_initial_s=30.0)
    supervisor = StreamSupervisor(lambda: FakeStream(40), SlowMeasurer(0.02), sink, config)
    _run(supervisor, 2.0)
    rows = sink.by_frame()
    assert [r[0] for r in rows] == list(range(40))  # every frame once, none invented
    statuses = Counter(r[10] for r in rows)
    health = supervisor.health()
    assert statuses["dropped"] == health.frames_dropped > 0
    assert statuses["ok"] == health.frames_measured == len(sink.published)
    assert statuses["ok"] + statuses["dropped"] == 40 == health.frames_in
    assert all(r[2] is None for r in rows if r[10] == "dropped")
    assert sink.session == {"fps": 25.0}


def test_failed_connections_back_off_exponentially():
    opened: list[float] = []
    config = SupervisorConfig(backoff_initial_s=0.1, backoff_max_s=0.4)
    supervisor = StreamSupervisor(lambda: FakeStream(0, fail=True, opened=opened),
                                  SlowMeasurer(0.0), ListSink(), config)
    _run(supervisor, 1.6)
    waits = np.diff(opened)
    assert len(waits) >= 4
    np.testing.assert_allclose(waits[:4], [0.1, 0.2, 0.4, 0.4], atol=0.08)
    health = supervisor.health()
    assert health.reconnects == len(opened) - 1 and health.state in ("reconnecting", "stopped")
    assert "Connection refused" in health.last_error


def test_frames_the_calibration_cannot_measure_fail_the_stream(tmp_path_factory):
    clip = loop_clip(tmp_path_factory.getbasetemp() / "loop_clip")
    camera, vessel = read_camera(clip.file("camera.json")), read_vessel(clip.file("vessel.json"))
    measurer = LiveMeasurer(LiveSetup(camera, vessel, read_seed(clip.file("seed.json"), vessel).targets))
    sink = ListSink()
    supervisor = StreamSupervisor(lambda: FakeStream(5, size=(640, 480)), measurer, sink, SupervisorConfig())
    stop = threading.Event()
    supervisor.run(stop)  # returns by itself
    health = supervisor.health()
    assert health.state == "failed" and "640x480" in health.last_error and sink.rows == []
    with pytest.raises(TrackingError):
        measurer.measure(np.zeros((480, 640), np.uint8))


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    require_gstreamer()
    return loop_clip(tmp_path_factory.getbasetemp() / "loop_clip")


def _wait_for(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.mark.slow
def test_a_killed_then_a_hung_server_leave_gap_rows_and_measurement_resumes(loop):
    camera, vessel = read_camera(loop.file("camera.json")), read_vessel(loop.file("vessel.json"))
    measurer = LiveMeasurer(LiveSetup(camera, vessel, read_seed(loop.file("seed.json"), vessel).targets))
    sink = ListSink()
    config = SupervisorConfig(backoff_initial_s=0.25, backoff_max_s=1.0, watchdog_s=1.5,
                              watchdog_connect_s=4.0, batch_s=0.2)
    options = StreamOptions(open_timeout_s=2.0, read_timeout_s=3.0)
    server = RtspServer(loop.units).start()
    supervisor = StreamSupervisor(lambda: LiveStream(server.url, None, options), measurer, sink, config)
    stop = threading.Event()
    thread = threading.Thread(target=supervisor.run, args=(stop,))
    thread.start()

    def ok_count() -> int:
        return sum(r[10] == "ok" for r in sink.by_frame())

    try:
        _wait_for(lambda: ok_count() >= 75, 15, "3 s of measured frames")
        kill_started = time.time()
        server.kill()
        killed_at = time.time()
        time.sleep(1.5)
        restarted_at = time.time()
        server.start()
        _wait_for(lambda: ok_count() >= 150, 20, "measurement after the restart")
        server.pause()
        _wait_for(lambda: supervisor.health().watchdog_restarts >= 1, 10, "the watchdog")
        server.resume()
        n_before = ok_count()
        _wait_for(lambda: ok_count() >= n_before + 50, 25, "measurement after the hang")
    finally:
        stop.set()
        thread.join(20)
        server.kill()
    rows = sink.by_frame()
    frames = [r[0] for r in rows]
    assert frames == list(range(len(rows)))  # one row per frame, no duplicates, no holes

    # The first connection, frame by frame, against the ground truth of the loop.
    first_gap = next(k for k, r in enumerate(rows) if r[10] == "no_signal")
    segment = np.array([[np.nan] * 6 if r[2] is None else r[2:8] for r in rows[:first_gap]], float)
    truth = read_motions(loop.file("truth.csv")).motions
    start, err_m, err_deg = truth_offset(truth, segment)
    assert start == 0  # a new client gets the loop from its first frame
    assert err_m < 0.008 and err_deg < 0.35

    # The kill: no_signal rows fill the time the server was away (>= 1.5 s at 25 fps).
    # The last frame before it may be one already in flight when the server died, so its
    # arrival is allowed a little after the kill; the first one after it cannot precede the restart.
    gap = sink.gaps[0]
    assert kill_started - 0.5 < gap.t_before_s < killed_at + 0.5
    assert gap.t_after_s > restarted_at and gap.duration_s >= 1.5
    assert gap.n_frames == round(gap.duration_s * 25) - 1
    no_signal = [r for r in rows if r[10] == "no_signal"]
    assert [r[0] for r in no_signal[:gap.n_frames]] == list(range(gap.first_index, gap.first_index + gap.n_frames))
    health = supervisor.health()
    assert health.frames_no_signal == len(no_signal) == sum(g.n_frames for g in sink.gaps)
    assert len(sink.gaps) >= 2 and health.reconnects >= 2 and health.watchdog_restarts >= 1
    # Drops depend on the machine's load: counted and rare here; zero is a benchmark figure
    # (benchmarks/live_latency.py), not something a test on a shared machine can promise.
    assert health.frames_dropped <= max(2, 0.05 * health.frames_in)
    # Measured again after each outage, with the same zero (the reference never moves).
    assert sum(r[10] == "ok" for r in rows[first_gap:]) >= 100
    assert rows[0][2:8] == pytest.approx((0.0,) * 6, abs=1e-9)
