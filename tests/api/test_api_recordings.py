"""POST /api/v1/recordings: what is accepted, what is refused and why; the motions file.

Refusals leave nothing behind: no row in the database, no file on disk. A truncated but
readable video (MPEG-TS or Matroska cut short) is accepted and processed: the frames that
are in the file are measured, a frame cut in the middle is ``decode_error``.
"""

from __future__ import annotations

import json
from pathlib import Path

import av
import pytest
from auth_support import api_key_headers
from fastapi.testclient import TestClient
from jobs_support import add_site, cube_clip, upload  # noqa: F401

from vesselmotion.api.app import create_app
from vesselmotion.api.routers import exports as exports_router
from vesselmotion.db.models import JobRange, ProcessingJob, Source
from vesselmotion.db.repositories.samples import samples_in_range
from vesselmotion.db.session import session_scope
from vesselmotion.formats.motions import read_motions
from vesselmotion.settings import load_settings
from vesselmotion.workers.job_runner import run_job

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)


@pytest.fixture
def make_service(clean_env, migrated_url, cube_clip):  # noqa: ANN001, ANN201, F811
    """``make_service(**settings) -> (app, client, site ids)`` on the migrated database.

    The client acts as an operator (API key); anonymous requests are refused.
    """
    clients = []

    def make(**overrides):  # noqa: ANN202
        settings = load_settings(env_file=None, data_dir=clean_env / "data",
                                 database_url=migrated_url, anonymous_role="none", **overrides)
        app = create_app(settings)
        client = TestClient(app, headers=api_key_headers(app, "operator"))
        clients.append(client)
        return app, client, add_site(app.state.sessions, cube_clip)

    yield make
    for client in clients:
        client.close()


@pytest.fixture
def service(make_service):  # noqa: ANN001, ANN201
    """(app, client, site ids) with the default settings."""
    return make_service()


def _stored(app) -> tuple[int, int, int, list[Path]]:  # noqa: ANN001
    """(sources, jobs, ranges, files under recordings/)."""
    with session_scope(app.state.sessions) as session:
        counts = [session.query(m).count() for m in (Source, ProcessingJob, JobRange)]
    folder = app.state.settings.data_dir / "recordings"
    return (*counts, sorted(folder.glob("*")) if folder.exists() else [])


def _nothing_stored(app) -> bool:  # noqa: ANN001
    return _stored(app) == (0, 0, 0, [])


def _remux(src: Path, dst: Path) -> Path:
    """The same H.264 packets in another container (.mkv, .ts)."""
    with av.open(str(src)) as inp, av.open(str(dst), "w") as out:
        stream = out.add_stream_from_template(inp.streams.video[0])
        for packet in inp.demux(inp.streams.video[0]):
            if packet.dts is not None:
                packet.stream = stream
                out.mux(packet)
    return dst


def _cut(path: Path, share: float) -> Path:
    data = path.read_bytes()
    cut = path.with_name(f"cut{path.suffix}")
    cut.write_bytes(data[: int(len(data) * share)])
    return cut


def test_an_accepted_upload_is_stored_planned_and_queued(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, ids = service
    response = upload(client, cube_clip.video, {**ids, "seed": json.dumps(cube_clip.seed_json),
                                                "ranges": 3, "viewing_side": "starboard"})
    assert response.status_code == 202, response.text
    body = response.json()
    assert response.headers["location"] == body["links"]["job"] == f"/api/v1/jobs/{body['job_id']}"
    assert (body["frames_total"], body["frames_declared"], body["fps"]) == (50, 50, 25.0)
    assert body["ranges"] == [[0, 17], [17, 33], [33, 50]] and body["warnings"] == []
    sources, jobs, ranges, files = _stored(app)
    assert (sources, jobs, ranges, len(files)) == (1, 1, 3, 1)
    assert files[0].suffix == ".mp4" and files[0].read_bytes() == cube_clip.video.read_bytes()
    # One task per range is waiting in the embedded broker's queue folder.
    queue = app.state.settings.celery_dir / "queue"
    assert len([p for p in queue.iterdir() if p.suffix == ".msg"]) == 3
    job = client.get(body["links"]["job"]).json()
    assert (job["status"], job["frames_done"], job["eta_s"]) == ("queued", 0, None)


def test_a_text_file_is_refused_with_the_reason(service, tmp_path) -> None:  # noqa: ANN001
    app, client, ids = service
    text = tmp_path / "notes.mp4"
    text.write_text("these are not the frames you are looking for\n" * 100)
    response = upload(client, text, ids)
    assert response.status_code == 415
    assert response.json()["detail"].startswith("notes.mp4: cannot be opened as a video (")
    assert str(tmp_path) not in response.text and "recordings" not in response.text
    assert _nothing_stored(app)


def test_an_mp4_cut_before_its_index_is_refused(service, cube_clip, tmp_path) -> None:  # noqa: ANN001, F811
    app, client, ids = service
    cut = _cut(Path(cube_clip.video), 0.6)  # the moov atom is at the end: nothing to read
    response = upload(client, cut, ids)
    assert response.status_code == 415 and "cannot be opened as a video" in response.json()["detail"]
    assert _nothing_stored(app)


@pytest.mark.parametrize(("suffix", "present", "undecodable"), [
    (".mkv", 29, ()),               # cut between clusters: the frames before the cut are whole
    (".ts", 33, (29, 30, 31, 32)),  # cut inside a packet run: the last pictures are damaged
])
def test_a_truncated_video_is_processed_up_to_the_cut(service, cube_clip, tmp_path, suffix,  # noqa: ANN001, F811
                                                      present, undecodable) -> None:
    app, client, ids = service
    cut = _cut(_remux(Path(cube_clip.video), tmp_path / f"clip{suffix}"), 0.6)
    response = upload(client, cut, {**ids, "seed": json.dumps(cube_clip.seed_json), "ranges": 2})
    assert response.status_code == 202, response.text
    body = response.json()
    assert body["frames_total"] == present
    if body["frames_declared"] > present:
        assert "looks truncated" in body["warnings"][0]
    assert run_job(app.state.sessions, body["job_id"], "w1").status == "done"
    with session_scope(app.state.sessions) as session:
        rows = samples_in_range(session, body["source_id"])
    assert rows.frame.tolist() == list(range(present))
    assert [f for f, s in zip(rows.frame, rows.status) if s != "ok"] == list(undecodable)
    assert client.get(body["links"]["job"]).json()["frames_lost"] == len(undecodable)


def test_a_too_large_upload_is_refused_with_the_limit(make_service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, ids = make_service(max_upload_bytes=50_000)
    declared = upload(client, cube_clip.video, ids)  # Content-Length says it: refused up front
    assert declared.status_code == 413 and "50000" in declared.json()["detail"]
    data = cube_clip.video.read_bytes()

    def chunks():  # no Content-Length: counted while it streams
        boundary = b"--xyz"
        yield boundary + b'\r\nContent-Disposition: form-data; name="file"; filename="v.mp4"\r\n\r\n'
        for i in range(0, len(data), 16_384):
            yield data[i:i + 16_384]
        yield b"\r\n" + boundary + b"--\r\n"

    streamed = client.post("/api/v1/recordings", content=chunks(),
                           headers={"content-type": "multipart/form-data; boundary=xyz"})
    assert streamed.status_code == 413
    assert streamed.json()["detail"] == ("upload exceeds the limit of 50000 bytes "
                                         "(VM_MAX_UPLOAD_BYTES=50000)")
    assert _nothing_stored(app)


@pytest.mark.parametrize(("change", "status", "words"), [
    ({"berth_id": None}, 422, "berth_id: Field required"),
    ({"colour": "red"}, 422, "colour: Extra inputs are not permitted"),
    ({"vessel_id": 99}, 422, "vessel 99 does not exist"),
    ({"ranges": 0}, 422, "ranges: Input should be greater than or equal to 1"),
    ({"viewing_side": "upwind"}, 422, "viewing_side words must be among"),
    ({"seed": "{not json"}, 422, "seed: Invalid JSON"),
    ({"seed": json.dumps({"frame": 0, "targets": {"mast": {"top": [1, 2]}}})}, 422, "mast"),
    ({"seed": json.dumps({"frame": 60, "targets": {"cube_fwd": {"-x-y-z": [1, 2]}}})}, 422,
     "the seed is for frame 60 but video.mp4 has 50 frames"),
])
def test_bad_form_fields_are_refused_with_the_reason(service, cube_clip, change, status, words) -> None:  # noqa: ANN001, F811
    app, client, ids = service
    fields = {k: v for k, v in {**ids, **change}.items() if v is not None}
    response = upload(client, cube_clip.video, fields)
    assert response.status_code == status, response.text
    assert words in response.json()["detail"]
    assert _nothing_stored(app)


def test_a_camera_calibrated_at_another_size_is_refused(clean_env, migrated_url, cube_clip) -> None:  # noqa: ANN001, F811
    settings = load_settings(env_file=None, data_dir=clean_env / "data", database_url=migrated_url,
                             anonymous_role="none")
    app = create_app(settings)
    full_hd = {**cube_clip.camera_json, "image_size": [1920, 1080]}
    with TestClient(app, headers=api_key_headers(app, "operator")) as client:
        ids = add_site(app.state.sessions, cube_clip, full_hd)
        response = upload(client, cube_clip.video, {**ids, "seed": json.dumps(cube_clip.seed_json)})
    assert response.status_code == 422
    assert "frames are 960x540 but camera 1 was calibrated at 1920x1080" in response.json()["detail"]
    assert _nothing_stored(app)


def test_a_body_that_is_not_a_form_or_has_no_file_is_refused(service) -> None:  # noqa: ANN001
    app, client, ids = service
    assert client.post("/api/v1/recordings", json=ids).status_code == 415
    no_file = client.post("/api/v1/recordings", data={k: str(v) for k, v in ids.items()},
                          files={"other": ("x.txt", b"hello")})
    assert no_file.status_code == 422 and "no file part named 'file'" in no_file.json()["detail"]
    assert _nothing_stored(app)


def test_unknown_jobs_and_sources_are_404(service) -> None:  # noqa: ANN001
    _app, client, _ids = service
    for method, url in (("get", "/api/v1/jobs/7"), ("post", "/api/v1/jobs/7/cancel"),
                        ("post", "/api/v1/jobs/7/retry"), ("get", "/api/v1/sources/7/motions")):
        response = getattr(client, method)(url)
        assert response.status_code == 404 and "7 does not exist" in response.json()["detail"]


def test_the_motions_file_streams_every_row_once(service, cube_clip, monkeypatch) -> None:  # noqa: ANN001, F811
    app, client, ids = service
    body = upload(client, cube_clip.video, {**ids, "seed": json.dumps(cube_clip.seed_json)}).json()
    empty = client.get(body["links"]["motions"])
    assert empty.status_code == 200 and empty.headers["content-type"].startswith("text/csv")
    assert empty.text.splitlines()[-1].startswith("t,frame,surge")  # header only, no rows yet
    run_job(app.state.sessions, body["job_id"], "w1")
    monkeypatch.setattr(exports_router, "EXPORT_PAGE_ROWS", 7)  # 8 pages of 7 rows or fewer
    path = Path(app.state.settings.data_dir) / "motions.csv"
    path.write_text(client.get(body["links"]["motions"]).text)
    streamed = read_motions(path)
    assert streamed.frame.tolist() == list(range(50))
    assert streamed.meta["source_id"] == str(body["source_id"])
    with session_scope(app.state.sessions) as session:
        stored = samples_in_range(session, body["source_id"])
    # The file keeps 1 nm and 1e-7 deg.
    assert abs(streamed.motions - stored.motions).max() < 1e-6
    as_json = client.get(body["links"]["motions"].replace("csv", "json")).json()
    assert len(as_json["frame"]) == 50
    assert client.get(body["links"]["motions"].replace("csv", "xml")).status_code == 404
