"""Helpers of the live-stream service tests: a database with a calibrated camera, a real
uvicorn server on loopback, a Server-Sent Events reader, and waiting with a deadline."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import httpx
import uvicorn

from rtsp_server import LoopClip, free_port


@dataclass(frozen=True)
class Ids:
    berth: int
    camera: int
    vessel: int
    other_berth: int
    uncalibrated_camera: int


def seed_database(database_url: str, clip: LoopClip) -> Ids:
    """Migrate and add a berth with the clip's calibrated camera and vessel (and a second,
    uncalibrated camera at another berth)."""
    from vesselmotion.db import migrate
    from vesselmotion.db.repositories import berths, cameras, vessels
    from vesselmotion.db.session import make_engine, session_factory, session_scope

    migrate.upgrade(database_url)
    engine = make_engine(database_url)
    try:
        with session_scope(session_factory(engine)) as s:
            berth = berths.create_berth(s, "Quay 1")
            camera = cameras.create_camera(s, berth.id, "cam A")
            cameras.add_calibration(s, camera.id, json.loads(clip.file("camera.json").read_text()))
            vessel = vessels.create_vessel(s, "model", json.loads(clip.file("vessel.json").read_text()),
                                           scale=100)
            other = berths.create_berth(s, "Quay 2")
            bare = cameras.create_camera(s, other.id, "cam B", stream_url="rtsp://127.0.0.1:1/none")
            return Ids(berth.id, camera.id, vessel.id, other.id, bare.id)
    finally:
        engine.dispose()


@contextmanager
def serving(app: Any) -> Iterator[str]:
    """Run ``app`` in uvicorn on 127.0.0.1 (lifespan included); yields the base URL."""
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                                           lifespan="on"))
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    wait_for(lambda: server.started or not thread.is_alive(), 20, "uvicorn to start")
    assert server.started, "uvicorn did not start"
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(30)
        assert not thread.is_alive(), "uvicorn did not stop"


def sse_events(url: str, stop: Callable[[list[tuple[str, Any]]], bool],
               timeout_s: float = 20.0, headers: Any = None) -> list[tuple[str, Any]]:
    """``(event, data)`` pairs from an SSE endpoint until ``stop(events)`` or the timeout
    (``headers``: e.g. an API key's)."""
    events: list[tuple[str, Any]] = []
    deadline = time.monotonic() + timeout_s
    with httpx.stream("GET", url, timeout=httpx.Timeout(5.0, read=timeout_s),
                      headers=headers) as response:
        assert response.status_code == 200, response.read()
        assert response.headers["content-type"].startswith("text/event-stream")
        event, data = "message", []
        for line in response.iter_lines():
            if line.startswith("event:"):
                event = line[6:].strip()
            elif line.startswith("data:"):
                data.append(line[5:].strip())
            elif line == "" and data:
                events.append((event, json.loads("\n".join(data))))
                event, data = "message", []
                if stop(events):
                    break
            if time.monotonic() > deadline:
                raise AssertionError(f"SSE: stop condition not met within {timeout_s} s "
                                     f"({len(events)} events)")
    return events


def wait_for(predicate: Callable[[], Any], timeout_s: float, what: str, every_s: float = 0.1) -> Any:
    """The first truthy ``predicate()`` within ``timeout_s``, else AssertionError naming ``what``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(every_s)
