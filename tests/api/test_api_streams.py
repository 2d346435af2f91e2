"""Streams through the API (embedded set-up: the streams run inside the API server).

Validation needs no server; the life cycle runs a real uvicorn on loopback against a real
RTSP server with a log-in: start, rows in the database, health, the SSE feed (recent
window, then live samples), stop, and a restart of the service that resumes the stream.
"""

from __future__ import annotations

import json
import logging
import time

import httpx
import pytest
from auth_support import api_key_headers
from fastapi.testclient import TestClient
from live_support import seed_database, serving, sse_events, wait_for
from rtsp_server import RtspServer, loop_clip, require_gstreamer

from vesselmotion.api.app import create_app
from vesselmotion.db.repositories import samples, sources
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.settings import load_settings
from vesselmotion.workers.streams import SESSION_KEY

PASSWORD = "s3cr%t/p@ss"


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    return loop_clip(tmp_path_factory.getbasetemp() / "loop_clip")


@pytest.fixture
def settings(clean_env):
    return load_settings(env_file=None, anonymous_role="none")


def _operator_client(settings) -> TestClient:
    """A client of a new app (no lifespan: nothing has to run) acting as an operator."""
    app = create_app(settings)
    return TestClient(app, headers=api_key_headers(app, "operator"))


@pytest.fixture
def ids(settings, clip):
    return seed_database(settings.database_url, clip)


def _body(ids, clip, **changes):
    body = {"berth_id": ids.berth, "camera_id": ids.camera, "vessel_id": ids.vessel,
            "url": "rtsp://127.0.0.1:8554/clip", "seed": json.loads(clip.file("seed.json").read_text())}
    body.update(changes)
    return {k: v for k, v in body.items() if v is not None}


@pytest.mark.parametrize("changes, status, words", [
    ({"berth_id": 999}, 404, "berth 999 does not exist"),
    ({"camera_id": 999}, 404, "camera 999 does not exist"),
    ({"vessel_id": 999}, 404, "vessel 999 does not exist"),
    ({"camera_id": "uncalibrated"}, 422, "is at berth"),
    ({"berth_id": "other", "camera_id": "uncalibrated"}, 422, "no active calibration"),
    ({"url": "file:///etc/passwd"}, 422, "not a live stream URL"),
    ({"url": None}, 422, "has no stream URL"),
    ({"seed": {"frame": 0, "targets": {"nope": {"+x+y+z": [1, 2]}}}}, 422, "'nope' is unknown"),
    ({"seed": None, "viewing_side": "portside"}, 422, "viewing_side"),
    ({"fps": 0}, 422, "greater than 0"),
    ({"colour": True}, 422, "Extra inputs"),
])
def test_a_stream_that_cannot_work_is_refused_with_the_reason(settings, ids, clip, changes, status, words):
    named = {"uncalibrated": ids.uncalibrated_camera, "other": ids.other_berth}
    changes = {k: named.get(v, v) if isinstance(v, str) else v for k, v in changes.items()}
    client = _operator_client(settings)
    response = client.post("/api/v1/streams", json=_body(ids, clip, **changes))
    assert response.status_code == status, response.text
    assert words in response.text
    assert client.get("/api/v1/streams").json() == []  # nothing was created


def test_unknown_streams_and_berths_are_404(settings, ids):
    client = _operator_client(settings)
    for method, path in [("get", "/api/v1/streams/5"), ("get", "/api/v1/streams/5/health"),
                         ("post", "/api/v1/streams/5/stop"), ("get", "/api/v1/berths/999/live")]:
        response = getattr(client, method)(path)
        assert response.status_code == 404, (path, response.text)


@pytest.fixture
def rtsp(clip):
    require_gstreamer()
    with RtspServer(clip.units, username="op", password=PASSWORD) as server:
        yield server


def _rows(settings, source_id):
    engine = make_engine(settings.database_url)
    try:
        with session_scope(session_factory(engine)) as s:
            series = samples.samples_in_range(s, source_id)
            source = sources.get_source(s, source_id)
            return series, source.status, dict(source.seed or {})
    finally:
        engine.dispose()


@pytest.mark.slow
def test_a_stream_is_started_measured_fed_live_stopped_and_resumed(settings, ids, clip, rtsp, caplog):
    caplog.set_level(logging.DEBUG)
    body = _body(ids, clip, url=rtsp.url, credentials={"username": "op", "password": PASSWORD})
    app = create_app(settings)
    api = httpx.Client(headers=api_key_headers(app, "operator"))
    with serving(app) as base:
        started = api.post(f"{base}/api/v1/streams", json=body)
        assert started.status_code == 201, started.text
        stream = started.json()
        assert stream["url"] == rtsp.url and stream["status"] == "live" and stream["seeded"]
        sid = stream["id"]
        assert api.post(f"{base}/api/v1/streams", json=body).status_code == 409  # one per camera

        wait_for(lambda: len(_rows(settings, sid)[0]) >= 50, 15, "2 s of rows in the database")
        health = api.get(f"{base}/api/v1/streams/{sid}/health").json()
        assert health["state"] == "streaming" and health["fps_nominal"] == 25.0
        assert 20 <= health["fps_measured"] <= 30
        # Drops depend on the machine's load (a benchmark figure: benchmarks/live_latency.py,
        # 0 in 10 min on a quiet machine); here they must be counted and rare, not absent.
        # A busy machine can drop a burst while the pipeline starts (10 of the first 75 frames
        # in one CI run), so "rare" is judged over the next 2 s of streaming.
        assert 0 <= health["frames_dropped"] <= health["frames_in"]

        def two_more_seconds():
            now = api.get(f"{base}/api/v1/streams/{sid}/health").json()
            return now if now["frames_in"] >= health["frames_in"] + 50 else None

        later = wait_for(two_more_seconds, 15, "2 s more of frames")
        dropped, arrived = (later[k] - health[k] for k in ("frames_dropped", "frames_in"))
        assert 0 <= dropped <= max(2, 0.05 * arrived)
        assert health["latency_p50_ms"] < 150 and health["reconnects"] == 0

        # A client connecting now gets the last minute first, then live samples.
        def window_then_live(ev):
            # Stop on live samples after the window, not on a count the window alone can
            # reach (on a loaded machine more than 3 s of rows are stored by the time we connect).
            seen = [e for e, _ in ev]
            return "window_end" in seen and seen[seen.index("window_end") + 1:].count("sample") >= 30

        events = sse_events(f"{base}/api/v1/berths/{ids.berth}/live", window_then_live, headers=api.headers)
        kinds = [e for e, _ in events]
        end = kinds.index("window_end")
        window = [d for e, d in events[:end] if e == "sample"]
        live = [d for e, d in events[end + 1:] if e == "sample"]
        assert events[end][1]["n"] == len(window) >= 50 and live
        frames = [d["frame"] for d in window + live]
        assert frames == list(range(frames[0], frames[0] + len(frames)))  # in order, each once
        assert window[0]["frame"] == 0 and window[0]["heave"] == pytest.approx(0.0, abs=1e-9)
        first = live[0]
        assert set(first) >= {"t", "frame", "surge", "sway", "heave", "roll", "pitch", "yaw", "status"}
        assert first["status"] == "ok" and abs(first["t"] - time.time()) < 5.0

        stopped = api.post(f"{base}/api/v1/streams/{sid}/stop").json()
        assert stopped["status"] == "stopped"
        wait_for(lambda: api.get(f"{base}/api/v1/streams/{sid}/health").json()["state"] == "stopped",
                 10, "the stream to stop")
        n_stopped = len(_rows(settings, sid)[0])
        time.sleep(0.5)
        assert len(_rows(settings, sid)[0]) == n_stopped
        listed = api.get(f"{base}/api/v1/streams").json()
        assert [s["id"] for s in listed] == [sid] and listed[0]["status"] == "stopped"

        # A second stream on the camera, left live when the service goes down...
        again = api.post(f"{base}/api/v1/streams", json=_body(ids, clip, url=rtsp.url))
        assert again.status_code == 201  # the camera's stored log-in is used
        sid2 = again.json()["id"]
        wait_for(lambda: len(_rows(settings, sid2)[0]) >= 25, 15, "rows of the second stream")
    before, status, doc = _rows(settings, sid2)
    assert status == "live" and SESSION_KEY in doc
    # ... comes back with the next service start, with the same zero and frame numbers after the old.
    time.sleep(1.0)
    with serving(create_app(settings)):
        wait_for(lambda: sum(s == "ok" for s in _rows(settings, sid2)[0].status) >= len(before) + 25,
                 20, "the resumed stream")
    after, _, doc_after = _rows(settings, sid2)
    assert doc_after[SESSION_KEY] == doc[SESSION_KEY]
    assert list(after.frame) == list(range(len(after)))
    resumed = after.frame > before.frame.max()
    gap = [s for s, r in zip(after.status, resumed) if r and s == "no_signal"]
    assert len(gap) >= 25  # at least 1 s down, one row per frame interval
    assert "ok" in [s for s, r in zip(after.status, resumed) if r]

    everything = " ".join([caplog.text, started.text, json.dumps(listed), json.dumps(health)])
    assert PASSWORD not in everything and "s3cr%25t" not in everything
