"""``vesselmotion demo install|remove`` and the demo camera (vesselmotion.demo).

The demo clip is rendered small here (480x270, 2 s) by shrinking the module's constants;
the truths are the clip's own ground truth (truth.csv) and its frame count.
"""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from vesselmotion.cli import main
from vesselmotion.db import migrate
from vesselmotion.db.repositories import berths, cameras, sources, vessels
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.demo import clip as demo_clip_module
from vesselmotion.demo.feed import DemoCamera, demo_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.motion.series import DOFS
from vesselmotion.settings import load_settings
from vesselmotion.workers import alarm_store

pytestmark = pytest.mark.slow

BASE_URL = "http://127.0.0.1:8765"


@pytest.fixture
def demo_env(clean_env: Path, monkeypatch: pytest.MonkeyPatch):  # noqa: ANN201
    """A migrated embedded data dir and a small demo clip; yields (settings, sessions)."""
    monkeypatch.setattr(demo_clip_module, "DEMO_SIZE_WH", (480, 270))
    monkeypatch.setattr(demo_clip_module, "DEMO_DURATION_S", 2.0)
    monkeypatch.setenv("VM_DATA_DIR", str(clean_env / "data"))
    settings = load_settings(env_file=None)
    migrate.upgrade(settings.database_url)
    engine = make_engine(settings.database_url)
    yield settings, session_factory(engine)
    engine.dispose()


def _demo_rows(sessions) -> dict:  # noqa: ANN001
    with session_scope(sessions) as s:
        berth = berths.get_berth_by_name(s, "Demo berth")
        if berth is None:
            return {}
        found = sources.list_sources(s, berth.id)
        return {"berth": berth.id, "cameras": [c.stream_url for c in cameras.list_cameras(s, berth.id)],
                "recordings": [(x.name, [j.status for j in x.jobs]) for x in found if x.kind == "recording"],
                "streams": [(x.uri, x.status, x.fps) for x in found if x.kind == "stream"],
                "setup": alarm_store.berth_setup(s, berth.id),
                "vessel": vessels.get_vessel_by_name(s, "Demo model (synthetic, 1:100)")}


def test_install_twice_adds_everything_once(demo_env) -> None:  # noqa: ANN001
    settings, sessions = demo_env
    runner = CliRunner()
    first = runner.invoke(main, ["demo", "install", "--base-url", BASE_URL], catch_exceptions=False)
    assert first.exit_code == 0, first.output
    second = runner.invoke(main, ["demo", "install", "--base-url", BASE_URL], catch_exceptions=False)
    assert second.exit_code == 0, second.output
    assert "kept" in second.output and "created" not in second.output
    rows = _demo_rows(sessions)
    url = f"{BASE_URL}/demo/stream.mjpeg"
    assert rows["cameras"] == [url]
    assert rows["recordings"] == [("Demo recording", ["queued"])]
    assert rows["streams"] == [(url, "live", 25.0)]
    assert {t.name for t in rows["vessel"].targets} == {"cube_fwd", "cube_aft", "bridge", "hull"}
    # The job waits in the embedded broker's queue folder for the worker of `make run`.
    assert len(list((settings.celery_dir / "queue").glob("*"))) == 1


def test_criteria_put_roll_in_alarm_and_pitch_in_warning(demo_env) -> None:  # noqa: ANN001
    settings, sessions = demo_env
    CliRunner().invoke(main, ["demo", "install"], catch_exceptions=False)
    setup = _demo_rows(sessions)["setup"]
    truth = read_motions(demo_clip_module.demo_clip(settings.data_dir).folder / "truth.csv")
    span = {d: float(np.ptp(truth.motions[:, i])) for i, d in enumerate(DOFS)}
    to_prototype = {"surge": 100, "sway": 100, "heave": 100, "roll": 1, "pitch": 1, "yaw": 1}
    ratio = {d: span[d] * to_prototype[d] / setup.criteria[d].limit for d in DOFS}
    assert all(setup.criteria[d].statistic == "peak_to_peak" for d in DOFS)
    warn = setup.settings.warning_fraction
    assert ratio["roll"] >= 1.0                        # alarm
    assert warn <= ratio["pitch"] < 1.0                # warning
    assert all(ratio[d] < warn for d in ("surge", "sway", "heave", "yaw"))  # normal
    assert setup.settings.window_s / np.sqrt(100) > demo_clip_module.DEMO_DURATION_S


def test_remove_takes_everything_away(demo_env) -> None:  # noqa: ANN001
    settings, sessions = demo_env
    runner = CliRunner()
    runner.invoke(main, ["demo", "install"], catch_exceptions=False)
    removed = runner.invoke(main, ["demo", "remove"], catch_exceptions=False)
    assert removed.exit_code == 0, removed.output
    assert _demo_rows(sessions) == {}
    with session_scope(sessions) as s:
        assert vessels.get_vessel_by_name(s, "Demo model (synthetic, 1:100)") is None
        assert sources.list_sources(s) == []
    assert not (settings.data_dir / "demo").exists()
    assert not (settings.data_dir / "recordings" / "demo-recording.mp4").exists()
    again = runner.invoke(main, ["demo", "remove"], catch_exceptions=False)
    assert "nothing to remove" in again.output


def test_demo_camera_shows_the_frame_of_the_shared_clock(demo_env) -> None:  # noqa: ANN001
    settings, _ = demo_env
    assert demo_camera(settings.data_dir) is None
    folder = demo_clip_module.demo_clip(settings.data_dir).folder
    camera = demo_camera(settings.data_dir)
    assert isinstance(camera, DemoCamera) and camera.n_frames == 50
    assert camera.index_at(1000.0) == 0 and camera.index_at(1000.041) == 1 and camera.index_at(1002.0) == 0

    async def first_part() -> tuple[bytes, float]:
        parts = camera.parts()
        before = time.time()
        part = await parts.__anext__()
        await parts.aclose()
        return part, before

    part, before = asyncio.run(first_part())
    head, _, rest = part.partition(b"\r\n\r\n")
    assert head.startswith(b"--vmdemoframe\r\nContent-Type: image/jpeg")
    image = cv2.imdecode(np.frombuffer(rest[:-2], np.uint8), cv2.IMREAD_GRAYSCALE)
    from vesselmotion.ingest.sources import open_source

    with open_source(folder / "video.mp4") as src:
        frames = [f.image for f in src]
    shown = camera.index_at(before)
    diffs = [np.abs(image.astype(int) - frames[k]).mean() for k in range(len(frames))]
    assert int(np.argmin(diffs)) in (shown, (shown + 1) % 50)  # the clock may tick meanwhile
