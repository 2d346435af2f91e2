"""Processing jobs and their frame ranges, leased by workers.

A worker claims a range with :func:`claim_range` (a pending range, or one whose lease
expired because its worker died), renews the lease while it works and marks it done.
The claim is a conditional UPDATE, so two workers never hold the same range, on SQLite
and on PostgreSQL alike.
"""

from __future__ import annotations

from datetime import datetime, timedelta

from sqlalchemy import and_, or_, select, update
from sqlalchemy.orm import Session

from ..base import utcnow
from ..models import JobRange, ProcessingJob

__all__ = ["create_job", "get_job", "list_jobs", "start_job", "record_progress", "finish_job",
           "create_ranges", "claim_range", "renew_lease", "finish_range"]

_FINAL = ("done", "failed", "cancelled")
_CLAIM_RETRIES = 8


def create_job(session: Session, source_id: int, frames_total: int | None = None) -> ProcessingJob:
    """Queue a job over a source."""
    job = ProcessingJob(source_id=source_id, frames_total=frames_total, status="queued")
    session.add(job)
    session.flush()
    return job


def get_job(session: Session, job_id: int) -> ProcessingJob | None:
    """The job with this id, or None."""
    return session.get(ProcessingJob, job_id)


def list_jobs(session: Session, source_id: int) -> list[ProcessingJob]:
    """The jobs of a source, newest first."""
    query = select(ProcessingJob).where(ProcessingJob.source_id == source_id)
    return list(session.scalars(query.order_by(ProcessingJob.id.desc())))


def start_job(session: Session, job_id: int, now: datetime | None = None) -> ProcessingJob:
    """Mark a queued job running."""
    job = _job(session, job_id)
    job.status = "running"
    job.started_at = job.started_at or now or utcnow()
    session.flush()
    return job


def record_progress(session: Session, job_id: int, frames_done: int, frames_lost: int,
                    fps: float | None = None) -> ProcessingJob:
    """Set a job's counters (frames processed so far, frames without a measurement)."""
    job = _job(session, job_id)
    job.frames_done, job.frames_lost, job.fps = frames_done, frames_lost, fps
    session.flush()
    return job


def finish_job(session: Session, job_id: int, status: str, error: str | None = None,
               now: datetime | None = None) -> ProcessingJob:
    """End a job as "done", "failed" or "cancelled" (``error`` says why it failed)."""
    if status not in _FINAL:
        raise ValueError(f"a finished job's status is one of {_FINAL}, got {status!r}")
    job = _job(session, job_id)
    job.status, job.error, job.finished_at = status, error, now or utcnow()
    session.flush()
    return job


def _job(session: Session, job_id: int) -> ProcessingJob:
    job = session.get(ProcessingJob, job_id)
    if job is None:
        raise LookupError(f"processing job {job_id} does not exist")
    return job


def create_ranges(session: Session, job_id: int, frames_total: int,
                  frames_per_range: int) -> list[JobRange]:
    """Cut frames [0, frames_total) into consecutive pending ranges of a job."""
    if frames_total < 0 or frames_per_range <= 0:
        raise ValueError(f"need frames_total >= 0 and frames_per_range > 0, got "
                         f"{frames_total} and {frames_per_range}")
    ranges = [JobRange(job_id=job_id, start_frame=start,
                       end_frame=min(start + frames_per_range, frames_total), status="pending")
              for start in range(0, frames_total, frames_per_range)]
    session.add_all(ranges)
    session.flush()
    return ranges


def _claimable(now: datetime):  # noqa: ANN202 - a SQL expression
    expired = and_(JobRange.status == "leased", JobRange.lease_expires_at < now)
    return or_(JobRange.status == "pending", expired)


def claim_range(session: Session, job_id: int, owner: str, lease_s: float,
                now: datetime | None = None) -> JobRange | None:
    """Lease the first claimable range of a job to ``owner`` for ``lease_s`` seconds.

    Returns None when every range is done, failed or validly leased by someone else.
    """
    now = now or utcnow()
    for _ in range(_CLAIM_RETRIES):
        candidate = session.scalar(
            select(JobRange.id).where(JobRange.job_id == job_id, _claimable(now))
            .order_by(JobRange.start_frame).limit(1))
        if candidate is None:
            return None
        claimed = session.execute(
            update(JobRange).where(JobRange.id == candidate, _claimable(now))
            .values(status="leased", lease_owner=owner,
                    lease_expires_at=now + timedelta(seconds=lease_s),
                    attempts=JobRange.attempts + 1)
            .execution_options(synchronize_session=False))
        if claimed.rowcount == 1:
            return session.get(JobRange, candidate, populate_existing=True)
        # Another worker took it between our SELECT and UPDATE: look again.
    return None


def renew_lease(session: Session, range_id: int, owner: str, lease_s: float,
                now: datetime | None = None) -> bool:
    """Extend a lease still held by ``owner``; False when it was lost (expired and re-taken)."""
    now = now or utcnow()
    result = session.execute(
        update(JobRange).where(JobRange.id == range_id, JobRange.lease_owner == owner,
                               JobRange.status == "leased")
        .values(lease_expires_at=now + timedelta(seconds=lease_s))
        .execution_options(synchronize_session=False))
    return result.rowcount == 1


def finish_range(session: Session, range_id: int, owner: str, status: str = "done") -> bool:
    """Mark a leased range "done" or "failed"; False when ``owner`` no longer holds it."""
    if status not in ("done", "failed"):
        raise ValueError(f"a finished range is 'done' or 'failed', got {status!r}")
    result = session.execute(
        update(JobRange).where(JobRange.id == range_id, JobRange.lease_owner == owner,
                               JobRange.status == "leased")
        .values(status=status, lease_expires_at=None)
        .execution_options(synchronize_session=False))
    return result.rowcount == 1
