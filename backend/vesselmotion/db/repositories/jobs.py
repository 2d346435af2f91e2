"""Processing jobs and their frame ranges, leased by workers.

A worker claims a range with :func:`claim_range` (a pending range, or one whose lease
expired because its worker died), renews the lease while it works and marks it done.
The claim is a conditional UPDATE, so two workers never hold the same range, on SQLite
and on PostgreSQL alike.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import and_, case, func, or_, select, update
from sqlalchemy.orm import Session

from ..base import utcnow
from ..models import JobRange, MotionSample, ProcessingJob, Source

__all__ = ["create_job", "get_job", "list_jobs", "start_job", "record_progress", "finish_job",
           "create_ranges", "claim_range", "renew_lease", "finish_range",
           "create_planned_ranges", "update_job_config", "store_reference", "begin_job",
           "job_status", "release_range", "fail_job", "cancel_job", "reset_for_retry",
           "refresh_progress", "complete_if_done", "Reclaimable", "reclaimable_jobs",
           "ACTIVE_STATUSES", "NOT_MEASURED_STATUSES"]

#: Jobs that workers may still work on.
ACTIVE_STATUSES = ("queued", "running")
#: Sample statuses that are not a lost measurement (frames before the seed are expected).
NOT_MEASURED_STATUSES = ("ok", "before_seed")
# Weight of the newest interval in the job's frames/s (an exponential moving average).
_FPS_SMOOTHING = 0.3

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


# --------------------------------------------------------------- processing service


def create_planned_ranges(session: Session, job_id: int,
                          bounds: Sequence[tuple[int, int]]) -> list[JobRange]:
    """Add pending ranges ``[(start_frame, end_frame), ...]`` (consecutive, end exclusive)."""
    for (a, b), (c, _) in zip(bounds, bounds[1:]):
        if b != c:
            raise ValueError(f"ranges must be consecutive: [{a}, {b}) is followed by one from {c}")
    ranges = [JobRange(job_id=job_id, start_frame=a, end_frame=b, status="pending")
              for a, b in bounds]
    session.add_all(ranges)
    session.flush()
    return ranges


def update_job_config(session: Session, job_id: int, changes: Mapping[str, Any]) -> ProcessingJob:
    """Set keys of a job's ``config`` (the others are kept)."""
    job = _job(session, job_id)
    job.config = {**(job.config or {}), **changes}
    session.flush()
    return job


def store_reference(session: Session, job_id: int, reference: dict[str, Any]) -> dict[str, Any]:
    """Store the job's reference pose unless one is stored already; the stored one.

    Two workers starting together may both compute it: the first to write wins and the
    other gets that one back, so every range of a job uses the same pose.
    """
    session.execute(update(ProcessingJob)
                    .where(ProcessingJob.id == job_id, ProcessingJob.reference.is_(None))
                    .values(reference=reference)
                    .execution_options(synchronize_session=False))
    stored = session.scalar(select(ProcessingJob.reference).where(ProcessingJob.id == job_id))
    if stored is None:
        raise LookupError(f"processing job {job_id} does not exist")
    return stored


def begin_job(session: Session, job_id: int, now: datetime | None = None) -> bool:
    """queued -> running (and its source -> processing); False when it was not queued."""
    now = now or utcnow()
    started = session.execute(
        update(ProcessingJob).where(ProcessingJob.id == job_id, ProcessingJob.status == "queued")
        .values(status="running", started_at=func.coalesce(ProcessingJob.started_at, now),
                updated_at=now)
        .execution_options(synchronize_session=False)).rowcount == 1
    if started:
        _set_source_status(session, job_id, "processing")
    return started


def job_status(session: Session, job_id: int) -> str | None:
    """The job's status read from the database now (None: no such job)."""
    return session.scalar(select(ProcessingJob.status).where(ProcessingJob.id == job_id)
                          .execution_options(populate_existing=True))


def release_range(session: Session, range_id: int, owner: str) -> bool:
    """Give a leased range back (pending, no lease), e.g. when its job was cancelled."""
    result = session.execute(
        update(JobRange).where(JobRange.id == range_id, JobRange.lease_owner == owner,
                               JobRange.status == "leased")
        .values(status="pending", lease_owner=None, lease_expires_at=None)
        .execution_options(synchronize_session=False))
    return result.rowcount == 1


def fail_job(session: Session, job_id: int, error: str, now: datetime | None = None) -> bool:
    """End an active job as failed with ``error``; False when it had ended already."""
    return _end_active(session, job_id, "failed", error, now)


def cancel_job(session: Session, job_id: int, now: datetime | None = None) -> bool:
    """End an active job as cancelled (its workers stop at their next batch); False if ended."""
    return _end_active(session, job_id, "cancelled", None, now)


def _end_active(session: Session, job_id: int, status: str, error: str | None,
                now: datetime | None) -> bool:
    now = now or utcnow()
    ended = session.execute(
        update(ProcessingJob)
        .where(ProcessingJob.id == job_id, ProcessingJob.status.in_(ACTIVE_STATUSES))
        .values(status=status, error=error, finished_at=now, updated_at=now)
        .execution_options(synchronize_session=False)).rowcount == 1
    if ended:
        _set_source_status(session, job_id, "failed" if status == "failed" else "stopped")
    return ended


def reset_for_retry(session: Session, job_id: int) -> bool:
    """A failed or cancelled job -> queued; its unfinished ranges pending with no attempts.

    Ranges already done keep their rows and are not run again. False when the job is
    active or done.
    """
    reset = session.execute(
        update(ProcessingJob)
        .where(ProcessingJob.id == job_id, ProcessingJob.status.in_(("failed", "cancelled")))
        .values(status="queued", error=None, finished_at=None, started_at=None, fps=None)
        .execution_options(synchronize_session=False)).rowcount == 1
    if reset:
        session.execute(update(JobRange)
                        .where(JobRange.job_id == job_id, JobRange.status != "done")
                        .values(status="pending", lease_owner=None, lease_expires_at=None,
                                attempts=0)
                        .execution_options(synchronize_session=False))
        _set_source_status(session, job_id, "new")
    return reset


def _set_source_status(session: Session, job_id: int, status: str) -> None:
    source_id = select(ProcessingJob.source_id).where(ProcessingJob.id == job_id).scalar_subquery()
    session.execute(update(Source).where(Source.id == source_id).values(status=status)
                    .execution_options(synchronize_session=False))


def _one_if(condition):  # noqa: ANN001, ANN202 - SQL expressions
    return case((condition, 1), else_=0)


def _sample_counts(session: Session, source_id: int) -> tuple[int, int]:
    """(rows, rows that are lost measurements) of a source."""
    lost = func.sum(_one_if(MotionSample.status.not_in(NOT_MEASURED_STATUSES)))
    rows, n_lost = session.execute(select(func.count(), lost)
                                   .where(MotionSample.source_id == source_id)).one()
    return int(rows or 0), int(n_lost or 0)


def refresh_progress(session: Session, job_id: int, now: datetime | None = None) -> ProcessingJob:
    """Set the job's counters from its stored samples, and its frames/s.

    Counting rows (not adding up what each worker says it wrote) keeps ``frames_done``
    exact when a range is run again after its worker died. The rate is the rows added
    since the job row's last update over the time since, smoothed: it is the whole job's
    rate, whichever worker writes.
    """
    now = now or utcnow()
    job = session.get(ProcessingJob, job_id, populate_existing=True)
    if job is None:
        raise LookupError(f"processing job {job_id} does not exist")
    rows, lost = _sample_counts(session, job.source_id)
    elapsed_s = (now - job.updated_at).total_seconds()
    if rows > job.frames_done and elapsed_s > 0:
        rate = (rows - job.frames_done) / elapsed_s
        job.fps = rate if job.fps is None else _FPS_SMOOTHING * rate + (1 - _FPS_SMOOTHING) * job.fps
    job.frames_done, job.frames_lost, job.updated_at = rows, lost, now
    session.flush()
    return job


def complete_if_done(session: Session, job_id: int, now: datetime | None = None) -> bool:
    """Mark a running job done when every range is done (counters final, source ready).

    Returns True for the one caller that completed it.
    """
    now = now or utcnow()
    open_ranges = session.scalar(select(func.count()).select_from(JobRange)
                                 .where(JobRange.job_id == job_id, JobRange.status != "done"))
    if open_ranges:
        return False
    done = session.execute(
        update(ProcessingJob).where(ProcessingJob.id == job_id, ProcessingJob.status == "running")
        .values(status="done", finished_at=now)
        .execution_options(synchronize_session=False)).rowcount == 1
    if done:
        job = refresh_progress(session, job_id, now)
        job.frames_total = job.frames_done
        _set_source_status(session, job_id, "ready")
        session.flush()
    return done


@dataclass(frozen=True)
class Reclaimable:
    """Active jobs that need a worker, and when the next live lease of any job expires."""

    job_ids: tuple[int, ...]
    next_expiry: datetime | None


def reclaimable_jobs(session: Session, include_queued: bool = False,
                     now: datetime | None = None) -> Reclaimable:
    """Jobs with a range whose lease expired, or with pending ranges and no live lease.

    A job that some worker still holds a live lease on is left to that worker, unless one
    of its leases expired (its worker died). Queued jobs are included on request only
    (at a worker's start): normally their task is still in the queue.
    """
    now = now or utcnow()
    statuses = ACTIVE_STATUSES if include_queued else ("running",)
    live = and_(JobRange.status == "leased", JobRange.lease_expires_at >= now)
    expired = and_(JobRange.status == "leased", JobRange.lease_expires_at < now)
    per_job = (select(JobRange.job_id, func.sum(_one_if(expired)),
                      func.sum(_one_if(JobRange.status == "pending")), func.sum(_one_if(live)))
               .join(ProcessingJob, ProcessingJob.id == JobRange.job_id)
               .where(ProcessingJob.status.in_(statuses))
               .group_by(JobRange.job_id))
    ids = tuple(job_id for job_id, n_expired, n_pending, n_live in session.execute(per_job)
                if n_expired or (n_pending and not n_live))
    next_expiry = session.scalar(
        select(func.min(JobRange.lease_expires_at)).join(ProcessingJob)
        .where(ProcessingJob.status.in_(ACTIVE_STATUSES), live))
    return Reclaimable(ids, next_expiry)
