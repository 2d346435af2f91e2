"""With Redis: ``vesselmotion streams run`` measures in its own process, the API serves the
health and the SSE feed from Redis, and a restarted process resumes with the same zero."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import httpx
import numpy as np
import pytest
from auth_support import api_key_headers
from live_support import seed_database, serving, sse_events, wait_for
from rtsp_server import RtspServer, loop_clip, require_gstreamer, truth_offset

from vesselmotion.api.app import create_app
from vesselmotion.db.repositories import samples
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.formats.motions import read_motions
from vesselmotion.settings import load_settings

pytestmark = [pytest.mark.redis, pytest.mark.slow]


class StreamsProcess:
    """A real ``vesselmotion streams run`` with the given VM_ variables."""

    def __init__(self, variables: dict[str, str], log: Path) -> None:
        env = {k: v for k, v in os.environ.items() if not k.upper().startswith("VM_")} | variables
        self.log = log.open("ab")
        command = [str(Path(sys.executable).with_name("vesselmotion")), "streams", "run", "--poll", "0.2"]
        self.process = subprocess.Popen(command, env=env, stdout=self.log, stderr=subprocess.STDOUT)

    def terminate(self) -> int:
        self.process.send_signal(signal.SIGTERM)
        try:
            return self.process.wait(30)
        finally:
            self.kill()

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(10)
        self.log.close()


def _series(url: str, source_id: int):
    engine = make_engine(url)
    try:
        with session_scope(session_factory(engine)) as s:
            return samples.samples_in_range(s, source_id)
    finally:
        engine.dispose()


def test_streams_run_apart_with_redis_and_resume_after_a_restart(clean_env, redis_test_url, tmp_path_factory):
    require_gstreamer()
    clip = loop_clip(tmp_path_factory.getbasetemp() / "loop_clip")
    variables = {"VM_DATA_DIR": str(clean_env / "data"), "VM_REDIS_URL": redis_test_url}
    settings = load_settings(env_file=None, data_dir=clean_env / "data", redis_url=redis_test_url,
                             anonymous_role="none")
    ids = seed_database(settings.database_url, clip)
    body = {"berth_id": ids.berth, "camera_id": ids.camera, "vessel_id": ids.vessel,
            "seed": json.loads(clip.file("seed.json").read_text()), "viewing_side": "starboard"}
    server = RtspServer(clip.units).start()
    procs: list[StreamsProcess] = []
    try:
        app = create_app(settings)
        auth = api_key_headers(app, "operator")
        with serving(app) as base:
            sid = httpx.post(f"{base}/api/v1/streams", json={**body, "url": server.url},
                             headers=auth).json()["id"]

            def health() -> dict:
                return httpx.get(f"{base}/api/v1/streams/{sid}/health", headers=auth).json()

            assert health()["state"] == "not running"  # with Redis the API runs no streams

            procs.append(StreamsProcess(variables, clean_env / "streams.log"))
            wait_for(lambda: health()["state"] == "streaming", 20, "the streams process")
            assert health()["owner"].split(":")[1] == str(procs[0].process.pid)
            events = sse_events(f"{base}/api/v1/berths/{ids.berth}/live",
                                lambda ev: sum(e == "sample" for e, _ in ev) >= 60, headers=auth)
            live = [d for e, d in events if e == "sample"]
            assert [d["frame"] for d in live] == list(range(live[0]["frame"], live[0]["frame"] + len(live)))
            assert procs[0].terminate() == 0
            first = _series(settings.database_url, sid)
            assert set(first.status) == {"ok"} and list(first.frame) == list(range(len(first)))

            # The camera comes back mid-loop (frame 50) and the service restarts.
            server.kill()
            server = RtspServer(clip.units, port=server.port, first_frame=50).start()
            procs.append(StreamsProcess(variables, clean_env / "streams.log"))
            wait_for(lambda: sum(s == "ok" for s in _series(settings.database_url, sid).status)
                     >= len(first) + 50, 30, "the resumed stream")
            assert procs[1].terminate() == 0
    finally:
        for proc in procs:
            proc.kill()
        server.kill()
    after = _series(settings.database_url, sid)
    assert list(after.frame) == list(range(len(after)))
    resumed = after.frame > first.frame.max()
    assert "no_signal" in [s for s, r in zip(after.status, resumed) if r]
    # Frames after the restart are loop frames 50, 51... measured against the session's
    # zero, loop frame 0: the truth itself (a zero taken again would read 0 at frame 50).
    back = np.flatnonzero(resumed & (np.array(after.status) != "no_signal"))
    segment = after.motions[back[0]:back[0] + 50]
    assert np.isfinite(segment[:, 0]).sum() >= 40
    truth = read_motions(clip.file("truth.csv")).motions
    start, err_m, err_deg = truth_offset(truth, segment, rereference=False)
    # Found again unaided (the cubes' 14 corners only, at 960x540): a little less accurate
    # than the seeded first session, and neighbouring frames of the loop fit alike.
    assert abs(start - 50) <= 1 and err_m < 0.010 and err_deg < 0.6
    assert np.abs(truth[50, :3]).max() > 0.015  # a zero taken again would be this far off
