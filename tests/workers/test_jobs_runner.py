"""The job runner in-process (no Celery): split and unsplit jobs against the CLI and the truth,
a dead worker's range taken over, cancel and retry, failures that say why.

The CLI tracks frame after frame; a range started afresh measures its first frame from a
detected pose instead of the previous frame's prediction, and the tracker's sub-pixel edge
search depends on that prediction. So the first range (which starts like the CLI) must equal
the CLI to the motions file's precision, and later ranges must agree with it within the
engine's measurement noise while being exactly as accurate against the ground truth.
"""

from __future__ import annotations

import json
import threading
import time
from datetime import timedelta

import numpy as np
import pytest
from auth_support import api_key_headers
from fastapi.testclient import TestClient
from jobs_support import add_site, cube_clip, max_differences, rmse, upload  # noqa: F401

from vesselmotion.api.app import create_app
from vesselmotion.db.base import utcnow
from vesselmotion.db.repositories import jobs as job_repo
from vesselmotion.db.repositories.samples import insert_samples, rows_from_series, samples_in_range
from vesselmotion.db.session import session_scope
from vesselmotion.settings import load_settings
from vesselmotion.workers.job_runner import MAX_ATTEMPTS, run_job

EXACT_M, EXACT_DEG = 1e-6, 1e-4  # the motions file's precision is finer still (1 nm, 1e-7 deg)
# Measured between a fresh start and continuous tracking on this clip: <= 0.74 mm and
# 0.036 deg; the engine's own error against the truth is 2.3 mm and 0.22 deg RMS here.
NOISE_M, NOISE_DEG = 2e-3, 0.2


@pytest.fixture
def service(clean_env, migrated_url, cube_clip):  # noqa: ANN001, ANN201, F811
    """(app, client, site ids) on a migrated database holding the cube clip's site."""
    settings = load_settings(env_file=None, data_dir=clean_env / "data", database_url=migrated_url,
                             anonymous_role="none")
    app = create_app(settings)
    with TestClient(app, headers=api_key_headers(app, "operator")) as client:
        yield app, client, add_site(app.state.sessions, cube_clip)


def _job(service, clip, seed=None, **fields) -> dict:  # noqa: ANN001
    """Upload the clip (202 expected); the accepted body."""
    _app, client, ids = service
    response = upload(client, clip.video, {**ids, "seed": json.dumps(seed or clip.seed_json), **fields})
    assert response.status_code == 202, response.text
    return response.json()


def _rows(app, source_id: int):  # noqa: ANN001, ANN202
    with session_scope(app.state.sessions) as session:
        return samples_in_range(session, source_id)


def _configure(app, job_id: int, **changes) -> None:  # noqa: ANN001
    with session_scope(app.state.sessions) as session:
        job_repo.update_job_config(session, job_id, changes)


def test_one_range_equals_the_cli(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    accepted = _job(service, cube_clip, ranges=1)
    assert accepted["ranges"] == [[0, 50]]
    assert run_job(app.state.sessions, accepted["job_id"], "w1").status == "done"
    rows = _rows(app, accepted["source_id"])
    assert rows.frame.tolist() == list(range(50))
    assert rows.status == cube_clip.cli.status
    dm, ddeg = max_differences(rows, cube_clip.cli)
    assert dm <= EXACT_M and ddeg <= EXACT_DEG


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_three_ranges_agree_with_the_cli_and_are_as_accurate(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    accepted = _job(service, cube_clip, ranges=3)
    bounds = [tuple(b) for b in accepted["ranges"]]
    assert bounds == [(0, 17), (17, 33), (33, 50)]
    result = run_job(app.state.sessions, accepted["job_id"], "w1")
    assert (result.ranges_done, result.status) == (3, "done")
    rows = _rows(app, accepted["source_id"])
    assert rows.frame.tolist() == list(range(50)) and rows.status == cube_clip.cli.status
    first_m, first_deg = max_differences(rows, cube_clip.cli, slice(0, 17))
    assert first_m <= EXACT_M and first_deg <= EXACT_DEG
    later_m, later_deg = max_differences(rows, cube_clip.cli, slice(17, 50))
    assert later_m <= NOISE_M and later_deg <= NOISE_DEG
    assert later_m > 0  # a fresh start is not continuous tracking: this test would notice
    np.testing.assert_allclose(rmse(rows, cube_clip.truth), rmse(cube_clip.cli, cube_clip.truth),
                               rtol=0.05)
    # Motions are against the one reference pose: zero at the seed frame (to rounding).
    assert np.all(np.abs(rows.motions[0]) < 1e-9)


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_a_dead_workers_range_is_taken_over_without_duplicates(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    finished = _job(service, cube_clip, ranges=3)
    run_job(app.state.sessions, finished["job_id"], "w1")
    expected = _rows(app, finished["source_id"])
    accepted = _job(service, cube_clip, ranges=3)
    job_id, source_id = accepted["job_id"], accepted["source_id"]
    with session_scope(app.state.sessions) as session:
        # Range 0 is done; a worker took the middle range two minutes ago with a 60 s
        # lease, wrote 6 of its rows and died.
        first, middle, _last = job_repo.get_job(session, job_id).ranges
        first.status = "done"
        middle.status, middle.lease_owner, middle.attempts = "leased", "dead", 1
        middle.lease_expires_at = utcnow() - timedelta(seconds=60)
        insert_samples(session, source_id, rows_from_series(_slice(expected, 0, 23)))
    result = run_job(app.state.sessions, job_id, "w2")
    assert result.status == "done"
    rows = _rows(app, source_id)
    assert rows.frame.tolist() == list(range(50))  # one row per frame, none missing
    # The same start gives the same rows: the takeover's rows equal an uninterrupted run's.
    np.testing.assert_array_equal(rows.motions, expected.motions)
    with session_scope(app.state.sessions) as session:
        job = job_repo.get_job(session, job_id)
        assert [r.attempts for r in job.ranges] == [0, 2, 1]
        assert (job.frames_done, job.frames_total, job.frames_lost) == (50, 50, 0)


def _slice(series, a: int, b: int):  # noqa: ANN001, ANN202
    from dataclasses import replace

    return replace(series, t_s=series.t_s[a:b], frame=series.frame[a:b],
                   motions=series.motions[a:b], rms_px=series.rms_px[a:b],
                   n_points=series.n_points[a:b], status=series.status[a:b])


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_cancel_stops_workers_and_retry_finishes_the_job(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    accepted = _job(service, cube_clip, ranges=2)
    job_id, source_id = accepted["job_id"], accepted["source_id"]
    # Small batches and a short lease: rows appear early and the heartbeat looks often.
    _configure(app, job_id, batch_frames=2, lease_s=0.3)
    outcome = {}
    worker = threading.Thread(target=lambda: outcome.update(r=run_job(app.state.sessions, job_id, "w1")))
    worker.start()
    deadline = time.monotonic() + 30
    while len(_rows(app, source_id)) == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert client.post(f"/api/v1/jobs/{job_id}/cancel").json()["status"] == "cancelled"
    worker.join(30)
    assert outcome["r"].status == "cancelled"
    after_cancel = len(_rows(app, source_id))
    assert 0 < after_cancel < 50
    job = client.get(f"/api/v1/jobs/{job_id}").json()
    assert "leased" not in [r["status"] for r in job["ranges"]]  # given back, not held
    assert client.post(f"/api/v1/jobs/{job_id}/cancel").status_code == 409
    retried = client.post(f"/api/v1/jobs/{job_id}/retry")
    assert retried.status_code == 202 and retried.json()["status"] == "queued"
    assert run_job(app.state.sessions, job_id, "w2").status == "done"
    assert _rows(app, source_id).frame.tolist() == list(range(50))
    assert client.post(f"/api/v1/jobs/{job_id}/retry").status_code == 409


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_a_seed_that_fits_nothing_fails_the_job_with_the_reason(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    shifted = {name: [xy[0] + 150, xy[1] + 90]
               for name, xy in cube_clip.seed_json["targets"]["cube_fwd"].items()}
    accepted = _job(service, cube_clip, seed={"frame": 0, "targets": {"cube_fwd": shifted}}, ranges=2)
    assert run_job(app.state.sessions, accepted["job_id"], "w1").status == "failed"
    job = client.get(f"/api/v1/jobs/{accepted['job_id']}").json()
    assert "no reference pose: " in job["error"]
    assert "seed" in job["error"]
    assert len(_rows(app, accepted["source_id"])) == 0


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_a_range_that_killed_its_workers_fails_the_job(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    accepted = _job(service, cube_clip, ranges=2)
    job_id = accepted["job_id"]
    with session_scope(app.state.sessions) as session:
        for i in range(MAX_ATTEMPTS):  # leased 5 times, each worker dying within its lease
            doomed = job_repo.claim_range(session, job_id, f"doomed{i}", lease_s=1,
                                          now=utcnow() - timedelta(seconds=60 - 2 * i))
            assert doomed.start_frame == 0
    assert run_job(app.state.sessions, job_id, "w1").status == "failed"
    job = client.get(f"/api/v1/jobs/{job_id}").json()
    assert f"started {MAX_ATTEMPTS} times and never finished" in job["error"]
    assert [r["status"] for r in job["ranges"]][0] == "failed"


def test_a_finished_or_unknown_job_is_left_alone(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    assert run_job(app.state.sessions, 999, "w1").status is None
    accepted = _job(service, cube_clip, ranges=1)
    assert client.post(f"/api/v1/jobs/{accepted['job_id']}/cancel").status_code == 200
    result = run_job(app.state.sessions, accepted["job_id"], "w1")
    assert (result.ranges_done, result.status) == (0, "cancelled")


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_a_job_without_a_usable_configuration_fails_with_the_reason(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, client, _ids = service
    accepted = _job(service, cube_clip, ranges=1)
    with session_scope(app.state.sessions) as session:
        job_repo.update_job_config(session, accepted["job_id"], {"batch_frame": 10})  # a typo
    assert run_job(app.state.sessions, accepted["job_id"], "w1").status == "failed"
    error = client.get(f"/api/v1/jobs/{accepted['job_id']}").json()["error"]
    assert error.startswith("bad job configuration: unknown job config keys ['batch_frame']")


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_progress_is_handed_out_after_every_batch_and_at_the_end(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, _client, ids = service
    accepted = _job(service, cube_clip, ranges=1)
    _configure(app, accepted["job_id"], batch_frames=20)
    messages: list[dict] = []
    assert run_job(app.state.sessions, accepted["job_id"], "w1", progress=messages.append).status == "done"
    # 50 frames in batches of 20: after 20, 40, then the last 10 with the range's end, then the job's end.
    assert [m["frames_done"] for m in messages] == [20, 40, 50, 50]
    assert all(m["type"] == "job" and m["job_id"] == accepted["job_id"] for m in messages)
    assert {m["berth_id"] for m in messages} == {ids["berth_id"]}
    assert messages[-1]["status"] == "done" and messages[-1]["frames_total"] == 50
    assert messages[0]["status"] == "running" and messages[0]["eta_s"] is not None


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_a_failing_progress_listener_does_not_stop_the_job(service, cube_clip) -> None:  # noqa: ANN001, F811
    app, _client, _ids = service
    accepted = _job(service, cube_clip, ranges=1)

    def broken(_message: dict) -> None:
        raise ConnectionError("redis went away")

    assert run_job(app.state.sessions, accepted["job_id"], "w1", progress=broken).status == "done"
    assert _rows(app, accepted["source_id"]).frame.tolist() == list(range(50))
