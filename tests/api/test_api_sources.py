"""/api/v1/sources: listing with filters, sorting and pages; one source; deletion rules."""

from __future__ import annotations

import pytest
from resources_support import add_source, resource_api, sample_rows  # noqa: F401

from vesselmotion.db.models import MotionSample, MotionSampleBlock
from vesselmotion.db.repositories import jobs as job_repo
from vesselmotion.db.repositories import sources as source_repo

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

URL = "/api/v1/sources"


@pytest.fixture
def three(resource_api):  # noqa: ANN001, ANN201, F811
    """(api, ids): two recordings at one berth (one "ready"), a live stream at another."""
    api = resource_api
    with api.session() as session:
        first = add_source(session, sample_rows(250))
        berth_id = source_repo.get_source(session, first).berth_id
        second = add_source(session, berth_id=berth_id)
        source_repo.set_source_status(session, first, "ready")
        stream = add_source(session, kind="stream", fps=None)
        source_repo.set_source_status(session, stream, "live")
    return api, {"first": first, "second": second, "stream": stream, "berth": berth_id}


def _ids(api, query: str = "") -> tuple[list[int], int]:  # noqa: ANN001
    page = api.client.get(f"{URL}?{query}", headers=api.viewer).json()
    return [s["id"] for s in page["items"]], page["total"]


def test_sources_are_listed_newest_first_filtered_and_paged(three) -> None:  # noqa: ANN001
    api, ids = three
    first, second, stream = ids["first"], ids["second"], ids["stream"]
    assert _ids(api) == ([stream, second, first], 3)
    assert _ids(api, f"berth_id={ids['berth']}") == ([second, first], 2)
    assert _ids(api, "kind=stream") == ([stream], 1)
    assert _ids(api, "status=ready") == ([first], 1)
    assert _ids(api, "sort=id&limit=2") == ([first, second], 3)
    assert _ids(api, "sort=id&limit=2&offset=2") == ([stream], 3)
    assert _ids(api, "kind=recording&status=live") == ([], 0)
    bad = api.client.get(f"{URL}?kind=video", headers=api.viewer)
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "kind"]


def test_one_source_shows_its_samples_and_latest_job(three) -> None:  # noqa: ANN001
    api, ids = three
    with api.session() as session:
        job = job_repo.create_job(session, ids["first"], frames_total=250)
    body = api.client.get(f"{URL}/{ids['first']}", headers=api.viewer).json()
    assert body["samples"] == {"n_samples": 250, "t_first_s": 0.0, "t_last_s": 249 / 25}
    assert body["job"]["id"] == job.id and body["job"]["status"] == "queued"
    assert body["links"]["csv"] == f"{URL}/{ids['first']}/motions.csv"
    assert body["url"] is None  # a recording's server path is never shown
    stream = api.client.get(f"{URL}/{ids['stream']}", headers=api.viewer).json()
    assert stream["url"].startswith("rtsp://") and stream["job"] is None
    assert stream["samples"] == {"n_samples": 0, "t_first_s": None, "t_last_s": None}
    missing = api.client.get(f"{URL}/999", headers=api.viewer)
    assert missing.status_code == 404 and missing.json()["detail"] == "source 999 does not exist"


def test_a_live_stream_or_a_running_job_blocks_deletion(three) -> None:  # noqa: ANN001
    api, ids = three
    live = api.client.delete(f"{URL}/{ids['stream']}", headers=api.admin)
    assert live.status_code == 409 and "stop it first" in live.json()["detail"]
    with api.session() as session:
        job = job_repo.create_job(session, ids["second"])
    busy = api.client.delete(f"{URL}/{ids['second']}", headers=api.admin)
    assert busy.status_code == 409 and f"jobs/{job.id}/cancel" in busy.json()["detail"]


def test_deleting_a_recording_removes_its_samples_blocks_and_video(three) -> None:  # noqa: ANN001
    api, ids = three
    folder = api.app.state.settings.data_dir / "recordings"
    folder.mkdir(parents=True)
    video = folder / "abc.mp4"
    video.write_bytes(b"video")
    outside = api.app.state.settings.data_dir / "keep.mp4"
    outside.write_bytes(b"mine")
    with api.session() as session:
        source_repo.get_source(session, ids["first"]).uri = str(video)
        source_repo.get_source(session, ids["second"]).uri = str(outside)
    assert api.client.delete(f"{URL}/{ids['first']}", headers=api.admin).status_code == 204
    assert api.client.delete(f"{URL}/{ids['second']}", headers=api.admin).status_code == 204
    assert not video.exists() and outside.exists()  # only files in the recordings folder
    with api.session() as session:
        assert session.query(MotionSample).count() == 0
        assert session.query(MotionSampleBlock).count() == 0
    assert api.client.get(f"{URL}/{ids['first']}", headers=api.viewer).status_code == 404
    assert api.client.delete(f"{URL}/{ids['first']}", headers=api.admin).status_code == 404
