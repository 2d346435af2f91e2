"""Pictures for the dashboard (api/routers/frames.py): a recording's frame, the model drawn
at the stored pose, a video's first frame for seeding.

Independent truth: the synthetic clip's own record of where every target point was drawn
in every frame (``truth_points.npz``) and its true motions (``truth.csv``). Stored as the
"measured" motions with the clip's true reference pose, the overlay must put each point
where the renderer drew it.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from vesselmotion.api.app import create_app
from vesselmotion.db.repositories import berths, cameras, jobs, samples, sources, vessels
from vesselmotion.db.session import session_scope
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.vessel import vessel_from_dict
from vesselmotion.ingest.sources import open_source
from vesselmotion.settings import load_settings

pytestmark = [pytest.mark.parametrize("db_url", ["sqlite"], indirect=True), pytest.mark.slow]

_CUBES = ("cube_fwd", "cube_aft")


@pytest.fixture
def frames_app(clean_env, migrated_url, small_clip):  # noqa: ANN001, ANN201
    """An app (anonymous viewers allowed) with the clip stored as a measured recording."""
    settings = load_settings(env_file=None, data_dir=clean_env / "data", database_url=migrated_url,
                             anonymous_role="viewer")
    app = create_app(settings)
    vessel_doc = json.loads(small_clip.vessel.read_text())
    vessel_doc["targets"] = [t for t in vessel_doc["targets"] if t["name"] in _CUBES]
    camera_doc = json.loads(small_clip.camera.read_text())
    truth = np.load(small_clip.folder / "truth_points.npz")
    with session_scope(app.state.sessions) as s:
        berth = berths.create_berth(s, "Quay 1")
        camera = cameras.create_camera(s, berth.id, "cam A")
        cameras.add_calibration(s, camera.id, camera_doc)
        parsed = vessel_from_dict(vessel_doc, "vessel")
        vessel = vessels.create_vessel(s, "model", vessel_doc, [(t.name, t.kind, t.points_m) for t in parsed.targets],
                                       scale=100)
        spec = sources.SourceSpec(kind="recording", berth_id=berth.id, camera_id=camera.id,
                                  vessel_id=vessel.id, uri=str(small_clip.video), fps=25.0)
        config = {"video_path": str(small_clip.video), "fps": 25.0, "camera": camera_doc, "vessel": vessel_doc}
        source, job = sources.create_recording(s, spec, config, 50, [(0, 50)])
        jobs.store_reference(s, job.id, {"frame": 0, "T_cam_from_vessel": truth["T_cam_from_vessel"][0].tolist()})
        samples.insert_samples(s, source.id, samples.rows_from_series(read_motions(small_clip.truth))[:40])
        ids = {"source": source.id, "vessel": vessel.id}
    with TestClient(app) as client:
        yield client, ids, truth


def test_overlay_puts_every_point_where_the_renderer_drew_it(frames_app) -> None:  # noqa: ANN001
    client, ids, truth = frames_app
    for frame in (0, 17, 39):
        view = client.get(f"/api/v1/sources/{ids['source']}/overlay", params={"frame": frame}).json()
        assert view["frame"] == frame and view["image_size"] == [960, 540]
        assert [t["name"] for t in view["targets"]] == list(_CUBES)
        assert view["sample"]["status"] == "ok" and view["note"] is None
        for target, point, xy, visible in zip(truth["targets"], truth["points"], truth["xy_px"][frame],
                                              truth["visible"][frame]):
            if target in _CUBES and visible:
                assert view["projected"][target][point] == pytest.approx(xy, abs=0.02)


def test_overlay_of_a_frame_not_measured_says_so(frames_app) -> None:  # noqa: ANN001
    client, ids, _ = frames_app
    view = client.get(f"/api/v1/sources/{ids['source']}/overlay", params={"frame": 45}).json()
    assert view["projected"] is None
    assert view["note"] == "frame 45 is not measured (yet)"


def test_frame_is_the_videos_frame_as_jpeg(frames_app, small_clip) -> None:  # noqa: ANN001
    client, ids, _ = frames_app
    got = client.get(f"/api/v1/sources/{ids['source']}/frame", params={"frame": 30})
    assert got.status_code == 200 and got.headers["content-type"] == "image/jpeg"
    image = cv2.imdecode(np.frombuffer(got.content, np.uint8), cv2.IMREAD_GRAYSCALE)
    with open_source(small_clip.video) as src:
        expected = next(f.image for f in src if f.index == 30)
    assert image.shape == expected.shape
    assert np.abs(image.astype(int) - expected).mean() < 2.0  # JPEG at quality 85


def test_missing_things_are_named(frames_app) -> None:  # noqa: ANN001
    client, ids, _ = frames_app
    assert client.get("/api/v1/sources/999/overlay").json()["detail"] == "source 999 does not exist"
    assert client.get(f"/api/v1/sources/{ids['source']}/frame", params={"frame": 50}).json()["detail"] \
        == "the recording has no frame 50"
    assert client.get("/demo/stream.mjpeg").json()["detail"].startswith("the demo is not installed")


def test_first_frame_of_an_upload_lists_the_points_to_seed(frames_app, small_clip) -> None:  # noqa: ANN001
    client, ids, _ = frames_app
    refused = client.post("/api/v1/frames/first", files={"file": ("clip.mp4", b"x")})
    assert refused.status_code == 401  # seeding is an operator's work
    from auth_support import api_key_headers

    headers = api_key_headers(client.app, "operator")
    with small_clip.video.open("rb") as handle:
        got = client.post("/api/v1/frames/first", headers=headers, data={"vessel_id": str(ids["vessel"])},
                          files={"file": ("clip.mp4", handle, "video/mp4")})
    assert got.status_code == 200, got.text
    view = got.json()
    assert view["frame"] == 0 and view["image_size"] == [960, 540]
    cube = view["targets"][0]
    assert len(cube["points"]) == 8 and len(cube["edges"]) == 12
    doc = next(t for t in json.loads(small_clip.vessel.read_text())["targets"] if t["name"] == cube["name"])
    (length, width, height), centre = doc["size"], doc["position"]  # of the bottom face
    assert doc["rpy_deg"] == [0, 0, 0]
    corner = [centre[0] + length / 2, centre[1] + width / 2, centre[2] + height]
    assert cube["points_m"]["+x+y+z"] == pytest.approx(corner, abs=1e-6)
    text = client.post("/api/v1/frames/first", headers=headers, files={"file": ("notes.mp4", b"not a video")})
    assert text.status_code == 415 and "notes.mp4" in text.json()["detail"]
    assert not list((client.app.state.settings.data_dir / "tmp").glob("*"))  # nothing kept
