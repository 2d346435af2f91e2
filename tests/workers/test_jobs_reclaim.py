"""The reclaim pass: which jobs get a task queued again, and when it looks next."""

from __future__ import annotations

from datetime import timedelta

import pytest

from vesselmotion.db.base import utcnow
from vesselmotion.db.repositories import jobs as job_repo
from vesselmotion.db.repositories import sources
from vesselmotion.db.session import session_factory, session_scope
from vesselmotion.workers.jobs import PROCESS_JOB_TASK, reclaim_once


class _Recorder:
    """Stands in for the Celery app: notes the tasks sent."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, list]] = []

    def send_task(self, name: str, args: list) -> None:
        self.sent.append((name, args))


@pytest.fixture
def factory(engine):  # noqa: ANN001, ANN201
    return session_factory(engine)


def _jobs(factory, site_ids: dict, n: int) -> list[int]:  # noqa: ANN001
    ids = []
    with session_scope(factory) as session:
        for i in range(n):
            spec = sources.SourceSpec(kind="recording", uri=f"/v/{i}.mp4", **site_ids)
            _source, job = sources.create_recording(session, spec, {}, 30, [(0, 10), (10, 20), (20, 30)])
            ids.append(job.id)
    return ids


@pytest.fixture
def site_ids(factory) -> dict:  # noqa: ANN001
    from vesselmotion.db.repositories import berths, cameras, vessels

    with session_scope(factory) as session:
        berth = berths.create_berth(session, "Quay 1")
        camera = cameras.create_camera(session, berth.id, "cam")
        vessel = vessels.create_vessel(session, "model", {"name": "model"})
        return {"berth_id": berth.id, "camera_id": camera.id, "vessel_id": vessel.id}


def test_nothing_to_reclaim_on_an_empty_database(factory) -> None:  # noqa: ANN001
    app = _Recorder()
    assert reclaim_once(factory, app, include_queued=True) is None
    assert app.sent == []


def test_dead_and_stalled_jobs_are_queued_live_ones_left_alone(factory, site_ids) -> None:  # noqa: ANN001
    live, dead, stalled, queued, done = _jobs(factory, site_ids, 5)
    now = utcnow()
    with session_scope(factory) as session:
        for job_id in (live, dead, stalled, done):
            job_repo.begin_job(session, job_id)
        # live: one range held by a working worker, the others pending (it will take them).
        job_repo.claim_range(session, live, "alive", lease_s=30, now=now)
        # dead: a worker took a range 2 minutes ago with a 60 s lease and never renewed it.
        job_repo.claim_range(session, dead, "alive", lease_s=30, now=now)
        job_repo.claim_range(session, dead, "dead", lease_s=60, now=now - timedelta(seconds=120))
        # stalled: running, ranges pending, nobody holds any (its task was lost).
        # queued: never started (its task is normally still in the queue).
        # done: finished long ago.
        job_repo.finish_job(session, done, "done")
    app = _Recorder()
    next_expiry = reclaim_once(factory, app)
    assert sorted(args[0] for _name, args in app.sent) == sorted([dead, stalled])
    assert {name for name, _ in app.sent} == {PROCESS_JOB_TASK}
    # It looks again when the earliest live lease could expire (30 s from now).
    assert abs((next_expiry - (now + timedelta(seconds=30))).total_seconds()) < 1e-3
    at_start = _Recorder()
    reclaim_once(factory, at_start, include_queued=True)
    assert sorted(args[0] for _name, args in at_start.sent) == sorted([dead, stalled, queued])
