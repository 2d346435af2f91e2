"""Live stream figures: a 25 fps synthetic camera over RTSP, measured by the service's code.

Usage::

    python benchmarks/live_latency.py [--minutes 10] [--size 1920x1080] [--cache DIR]

A seamless 4 s loop of the study-like scene (1080p by default) is rendered once into
``--cache`` and served by GStreamer's RTSP server on 127.0.0.1 (tests/rtsp_server.py,
``/usr/bin/python3`` with Debian's GStreamer packages) at 25 fps. The stream is measured
by the :class:`~vesselmotion.workers.streams.StreamManager` exactly as in the service —
decode, track, publish on the (in-process) live channel, rows into a SQLite database in
batches — for ``--minutes``. Printed: frames in, measured, dropped, no_signal; reconnects;
latency from capture to publication (p50, p99 over the whole run) and from capture to a
subscriber's receipt; the measuring process's CPU use. Targets (issue 5): no drops at
25 fps for 10 minutes, p50 <= 150 ms, p99 <= 400 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import resource
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from rtsp_server import RtspServer, gstreamer_problem, loop_clip  # noqa: E402

from vesselmotion.db import migrate  # noqa: E402
from vesselmotion.db.repositories import berths, cameras, samples, sources, vessels  # noqa: E402
from vesselmotion.db.session import make_engine, session_factory, session_scope  # noqa: E402
from vesselmotion.ingest.stream_supervisor import SupervisorConfig  # noqa: E402
from vesselmotion.live import InProcessChannel  # noqa: E402
from vesselmotion.workers.streams import ManagerConfig, StreamManager  # noqa: E402


def _database(folder: Path, clip, url: str) -> tuple[str, int, int]:
    """A migrated SQLite database with the clip's camera and vessel and a live stream source."""
    database = f"sqlite:///{folder / 'bench.db'}"
    migrate.upgrade(database)
    engine = make_engine(database)
    with session_scope(session_factory(engine)) as s:
        berth = berths.create_berth(s, "bench")
        camera = cameras.create_camera(s, berth.id, "cam")
        cameras.add_calibration(s, camera.id, json.loads(clip.file("camera.json").read_text()))
        vessel = vessels.create_vessel(s, "model", json.loads(clip.file("vessel.json").read_text()))
        seed = json.loads(clip.file("seed.json").read_text())
        spec = sources.SourceSpec("stream", berth.id, camera.id, vessel.id, url, seed=seed)
        source = sources.create_source(s, spec)
        sources.set_source_status(s, source.id, "live")
        ids = berth.id, source.id
    engine.dispose()
    return database, *ids


class _Subscriber:
    """Receives the berth's samples in an event loop of its own; keeps capture->receipt times."""

    def __init__(self, channel: InProcessChannel, berth_id: int) -> None:
        self.latencies_s: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=asyncio.run, args=(self._run(channel, berth_id),), daemon=True)
        self._thread.start()

    async def _run(self, channel: InProcessChannel, berth_id: int) -> None:
        async with channel.subscribe(berth_id) as sub:
            while not self._stop.is_set():
                message = await sub.get(0.5)
                if message is not None and message.get("type") == "sample":
                    self.latencies_s.append(time.time() - message["t"])

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f}"


@dataclass
class _Run:
    """What a run measured."""

    health: dict
    statuses: dict
    n_stored: int
    received_ms: np.ndarray
    cpu_fraction: float


def _run(clip, minutes: float) -> _Run:  # noqa: ANN001 - a rtsp_server.LoopClip
    """Serve the clip, let a StreamManager measure it for ``minutes``, collect the figures."""
    n_frames = int(minutes * 60 * 25)
    with tempfile.TemporaryDirectory() as tmp, RtspServer(clip.units) as server:
        database, berth_id, source_id = _database(Path(tmp), clip, server.url)
        channel, engine = InProcessChannel(), make_engine(database)
        config = ManagerConfig(supervisor=SupervisorConfig(latency_window=n_frames + 5000))
        manager = StreamManager(session_factory(engine), channel, config)
        subscriber = _Subscriber(channel, berth_id)
        cpu0, wall0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
        manager.start()
        try:
            end = time.monotonic() + minutes * 60
            while time.monotonic() < end:
                time.sleep(min(30.0, max(0.0, end - time.monotonic())))
                h = channel.get_state(f"stream:{source_id}:health") or {}
                print(f"  {h.get('frames_measured', 0)} measured, {h.get('frames_dropped', 0)} dropped, "
                      f"p50 {_fmt(h.get('latency_p50_ms'))} ms", flush=True)
        finally:
            manager.stop()
            subscriber.stop()
        cpu1, wall = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter() - wall0
        with session_scope(session_factory(engine)) as s:
            stored = samples.samples_in_range(s, source_id)
        engine.dispose()
    names, counts = np.unique(np.array(stored.status, dtype=str), return_counts=True)
    cpu_s = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)
    return _Run(channel.get_state(f"stream:{source_id}:health") or {},  # the final figures
                {str(k): int(v) for k, v in zip(names, counts)}, len(stored),
                np.array(subscriber.latencies_s) * 1000, cpu_s / wall)


def _report(run: _Run, minutes: float, size: tuple[int, int]) -> None:
    h = run.health
    print(f"run: {minutes:g} min of a {size[0]}x{size[1]} 25 fps RTSP stream")
    print(f"frames in {h.get('frames_in')}, measured {h.get('frames_measured')}, "
          f"dropped {h.get('frames_dropped')}, no_signal {h.get('frames_no_signal')}, "
          f"reconnects {h.get('reconnects')}, watchdog restarts {h.get('watchdog_restarts')}")
    print(f"rows stored {run.n_stored}: {run.statuses}")
    print(f"latency capture->publication: p50 {_fmt(h.get('latency_p50_ms'))} ms, "
          f"p99 {_fmt(h.get('latency_p99_ms'))} ms")
    if run.received_ms.size:
        r = run.received_ms
        print(f"latency capture->subscriber:  p50 {np.percentile(r, 50):.1f} ms, "
              f"p99 {np.percentile(r, 99):.1f} ms, max {r.max():.1f} ms ({r.size} samples)")
    print(f"measuring process CPU: {100 * run.cpu_fraction:.0f} % of one core "
          "(the RTSP server is a separate process)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--size", default="1920x1080", help="WxH of the synthetic camera")
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "vm_live_bench")
    args = parser.parse_args()
    problem = gstreamer_problem()
    if problem:
        sys.exit(problem)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    t0 = time.perf_counter()
    clip = loop_clip(args.cache / f"loop_{size[0]}x{size[1]}", size_wh=size)
    print(f"clip {size[0]}x{size[1]}, {clip.n_frames} frames at 25 fps, ready in "
          f"{time.perf_counter() - t0:.0f} s")
    _report(_run(clip, args.minutes), args.minutes, size)


if __name__ == "__main__":
    main()
