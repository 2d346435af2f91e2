"""Processing jobs: progress, cancel, retry.

- ``GET  /api/v1/jobs/{id}``: status, frames total/done/lost, frames/s, ETA, its ranges.
- ``POST /api/v1/jobs/{id}/cancel``: an active job ends "cancelled"; its workers stop at
  their next batch or heartbeat and give their ranges back (409 if it had ended).
- ``POST /api/v1/jobs/{id}/retry``: a failed or cancelled job is queued again; ranges
  already done are kept (409 otherwise). The tasks are queued after the commit.

A source's motions are read through ``/api/v1/sources/{id}/motions`` (``motions.py``) and
exported as ``motions.csv``/``.json``/``.parquet`` (``exports.py``).
"""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from ...db.repositories import jobs as job_repo
from ...db.session import session_scope
from ...workers.jobs import queue_job
from ..access import OperatorDep, ViewerDep
from ..deps import SessionDep
from ..job_schemas import API_PREFIX, JobOut, job_out

__all__ = ["router"]

router = APIRouter(prefix=API_PREFIX, tags=["jobs"])


def _found(session: Session, job_id: int):  # noqa: ANN202 - ProcessingJob
    job = job_repo.get_job(session, job_id)
    if job is None:
        raise HTTPException(404, f"job {job_id} does not exist")
    return job


@router.get("/jobs/{job_id}", response_model=JobOut)
def get_job(job_id: int, session: SessionDep, principal: ViewerDep) -> JobOut:
    """A job's progress."""
    return job_out(_found(session, job_id))


@router.post("/jobs/{job_id}/cancel", response_model=JobOut)
def cancel_job(job_id: int, request: Request, principal: OperatorDep) -> JobOut:
    """Cancel an active job (committed before the answer: its workers see it at once)."""
    with session_scope(request.app.state.sessions) as session:
        job = _found(session, job_id)
        if not job_repo.cancel_job(session, job_id):
            raise HTTPException(409, f"job {job_id} is {job.status}: only a queued or running "
                                     "job can be cancelled")
        session.refresh(job)
        return job_out(job)


@router.post("/jobs/{job_id}/retry", status_code=202, response_model=JobOut)
async def retry_job(job_id: int, request: Request, principal: OperatorDep) -> JSONResponse:
    """Queue a failed or cancelled job again (its finished ranges are kept)."""
    state = request.app.state
    body, n_ranges = await run_in_threadpool(_reset, state.sessions, job_id)
    try:
        await run_in_threadpool(queue_job, state.celery, job_id, n_ranges)
    except Exception as err:  # noqa: BLE001
        raise HTTPException(503, f"job {job_id} was reset but could not be queued "
                                 f"({type(err).__name__}); retry once the task queue is "
                                 "reachable") from None
    return JSONResponse(body.model_dump(mode="json"), status_code=202)


def _reset(sessions: sessionmaker[Session], job_id: int) -> tuple[JobOut, int]:
    with session_scope(sessions) as session:
        job = _found(session, job_id)
        if not job_repo.reset_for_retry(session, job_id):
            raise HTTPException(409, f"job {job_id} is {job.status}: only a failed or cancelled "
                                     "job can be retried")
        session.refresh(job)
        for r in job.ranges:
            session.refresh(r)
        return job_out(job), sum(r.status != "done" for r in job.ranges)
