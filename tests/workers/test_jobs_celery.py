"""Recordings through real Celery worker processes, the real Redis and PostgreSQL.

The upload goes through the API (queued on Redis db 15), separate ``celery worker``
processes measure the job into a fresh PostgreSQL schema, and the rows are judged against
the CLI. One worker is SIGKILLed in the middle of a job (with its pool child: the whole
process group, as when a machine dies); another worker, started afterwards, finishes the
job from the range leases alone, since Redis would redeliver the killed task only after its
visibility timeout of hours.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest
from auth_support import api_key_headers
from fastapi.testclient import TestClient
from jobs_support import add_site, cube_clip, max_differences, upload  # noqa: F401

from vesselmotion.api.app import create_app
from vesselmotion.db import migrate
from vesselmotion.db.repositories import jobs as job_repo
from vesselmotion.db.repositories.samples import count_samples, samples_in_range
from vesselmotion.db.session import session_scope
from vesselmotion.settings import load_settings

pytestmark = [pytest.mark.slow, pytest.mark.redis, pytest.mark.postgres]

EXACT_M, EXACT_DEG = 1e-6, 1e-4
NOISE_M, NOISE_DEG = 2e-3, 0.2  # a fresh range start against continuous tracking (see test_jobs_runner)


@pytest.fixture
def stack(clean_env: Path, pg_schema_url: str, redis_test_url: str, cube_clip):  # noqa: ANN001, ANN201, F811
    """(app, client, site ids, worker environment) on PostgreSQL and Redis."""
    migrate.upgrade(pg_schema_url)
    data_dir = clean_env / "data"
    settings = load_settings(env_file=None, data_dir=data_dir, database_url=pg_schema_url,
                             broker_url=redis_test_url, anonymous_role="none")
    app = create_app(settings)
    env = {"VM_DATA_DIR": str(data_dir), "VM_DATABASE_URL": pg_schema_url,
           "VM_BROKER_URL": redis_test_url}
    with TestClient(app, headers=api_key_headers(app, "operator")) as client:
        yield app, client, add_site(app.state.sessions, cube_clip), env


def _upload(client, clip, ids, ranges: int) -> dict:  # noqa: ANN001
    response = upload(client, clip.video, {**ids, "seed": json.dumps(clip.seed_json), "ranges": ranges})
    assert response.status_code == 202, response.text
    return response.json()


def _wait_done(client, job_id: int, worker, limit_s: float = 60.0) -> dict:  # noqa: ANN001
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        job = client.get(f"/api/v1/jobs/{job_id}").json()
        if job["status"] not in ("queued", "running"):
            return job
        assert worker.process.poll() is None, f"worker exited:\n{worker.log_tail()}"
        time.sleep(0.1)
    pytest.fail(f"job {job_id} not finished in {limit_s} s: {job}\n{worker.log_tail()}")


def _rows(app, source_id: int):  # noqa: ANN001, ANN202
    with session_scope(app.state.sessions) as session:
        return samples_in_range(session, source_id)


def test_split_and_unsplit_jobs_through_a_real_worker_match_the_cli(stack, cube_clip,  # noqa: ANN001, F811
                                                                     start_worker) -> None:
    app, client, ids, env = stack
    unsplit = _upload(client, cube_clip, ids, ranges=1)
    split = _upload(client, cube_clip, ids, ranges=3)
    worker = start_worker(env)
    for accepted in (unsplit, split):
        job = _wait_done(client, accepted["job_id"], worker)
        assert job["status"] == "done", job
        assert (job["frames_total"], job["frames_done"], job["frames_lost"]) == (50, 50, 0)
        assert job["fps"] > 0 and job["finished_at"] is not None
        rows = _rows(app, accepted["source_id"])
        assert rows.frame.tolist() == list(range(50)) and rows.status == cube_clip.cli.status
    assert _within(_rows(app, unsplit["source_id"]), cube_clip.cli, slice(0, 50), EXACT_M, EXACT_DEG)
    parts = _rows(app, split["source_id"])
    assert _within(parts, cube_clip.cli, slice(0, 17), EXACT_M, EXACT_DEG)
    assert _within(parts, cube_clip.cli, slice(17, 50), NOISE_M, NOISE_DEG)
    csv = client.get(split["links"]["motions"])
    assert csv.status_code == 200 and csv.text.count("\n") == 50 + 1 + 2  # rows, header, 2 comments


def test_a_sigkilled_worker_leaves_the_job_to_another(stack, cube_clip, start_worker) -> None:  # noqa: ANN001, F811
    app, client, ids, env = stack
    accepted = _upload(client, cube_clip, ids, ranges=3)
    job_id, source_id = accepted["job_id"], accepted["source_id"]
    with session_scope(app.state.sessions) as session:
        # Rows early (batches of 5) and a lease that expires 4 s after its worker died.
        job_repo.update_job_config(session, job_id, {"batch_frames": 5, "lease_s": 4.0})
    first = start_worker(env)
    deadline = time.monotonic() + 60
    while _count(app, source_id) < 5:
        assert time.monotonic() < deadline, f"no rows written:\n{first.log_tail()}"
        assert first.process.poll() is None, first.log_tail()
        time.sleep(0.01)
    os.killpg(first.process.pid, signal.SIGKILL)
    first.process.wait(10)
    written = _count(app, source_id)
    job = client.get(f"/api/v1/jobs/{job_id}").json()
    assert job["status"] == "running" and 5 <= written < 50, (job, written)
    held = [r for r in job["ranges"] if r["status"] == "leased"]
    assert len(held) == 1  # the dead worker's range, until its lease expires
    second = start_worker(env)
    job = _wait_done(client, job_id, second)
    assert job["status"] == "done", (job, second.log_tail())
    rows = _rows(app, source_id)
    assert rows.frame.tolist() == list(range(50))  # exactly one row per frame
    assert (job["frames_done"], job["frames_total"]) == (50, 50)
    taken_over = [r for r in job["ranges"] if r["start_frame"] == held[0]["start_frame"]][0]
    assert taken_over["attempts"] == 2
    assert _within(rows, cube_clip.cli, slice(0, 17), EXACT_M, EXACT_DEG)
    assert _within(rows, cube_clip.cli, slice(17, 50), NOISE_M, NOISE_DEG)


def _within(a, b, frames: slice, limit_m: float, limit_deg: float) -> bool:  # noqa: ANN001
    d_m, d_deg = max_differences(a, b, frames)
    return d_m <= limit_m and d_deg <= limit_deg


def _count(app, source_id: int) -> int:  # noqa: ANN001
    with session_scope(app.state.sessions) as session:
        return count_samples(session, source_id)
