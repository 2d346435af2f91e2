"""Processing jobs: progress, cancel, retry; and a source's measured motions as a file.

- ``GET  /api/v1/jobs/{id}``: status, frames total/done/lost, frames/s, ETA, its ranges.
- ``POST /api/v1/jobs/{id}/cancel``: an active job ends "cancelled"; its workers stop at
  their next batch or heartbeat and give their ranges back (409 if it had ended).
- ``POST /api/v1/jobs/{id}/retry``: a failed or cancelled job is queued again; ranges
  already done are kept (409 otherwise). The tasks are queued after the commit.
- ``GET  /api/v1/sources/{id}/motions?format=csv|json``: the motions file
  (../shared/formats.md) from the stored samples, the CSV streamed a minute at a time.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import Literal

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import JSONResponse, StreamingResponse
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from ...db.repositories import jobs as job_repo
from ...db.repositories.samples import samples_in_range, time_span
from ...db.repositories.sources import get_source
from ...db.session import session_scope
from ...formats.motions import motions_to_csv_lines, motions_to_dict
from ...workers.jobs import queue_job
from ..deps import SessionDep
from ..job_schemas import API_PREFIX, JobOut, job_out

__all__ = ["router", "CSV_WINDOW_S"]

router = APIRouter(prefix=API_PREFIX, tags=["jobs"])

#: Seconds of samples read per query while streaming a motions CSV.
CSV_WINDOW_S = 60.0


def _found(session: Session, job_id: int):  # noqa: ANN202 - ProcessingJob
    job = job_repo.get_job(session, job_id)
    if job is None:
        raise HTTPException(404, f"job {job_id} does not exist")
    return job


@router.get("/jobs/{job_id}", response_model=JobOut)
def get_job(job_id: int, session: SessionDep) -> JobOut:
    """A job's progress."""
    return job_out(_found(session, job_id))


@router.post("/jobs/{job_id}/cancel", response_model=JobOut)
def cancel_job(job_id: int, request: Request) -> JobOut:
    """Cancel an active job (committed before the answer: its workers see it at once)."""
    with session_scope(request.app.state.sessions) as session:
        job = _found(session, job_id)
        if not job_repo.cancel_job(session, job_id):
            raise HTTPException(409, f"job {job_id} is {job.status}: only a queued or running "
                                     "job can be cancelled")
        session.refresh(job)
        return job_out(job)


@router.post("/jobs/{job_id}/retry", status_code=202, response_model=JobOut)
async def retry_job(job_id: int, request: Request) -> JSONResponse:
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


@router.get("/sources/{source_id}/motions", response_model=None)
def source_motions(source_id: int, request: Request, session: SessionDep,
                   format: Literal["csv", "json"] = "csv") -> StreamingResponse | JSONResponse:  # noqa: A002
    """The source's motions file, one row per stored frame (NaN motions as empty fields)."""
    source = get_source(session, source_id)
    if source is None:
        raise HTTPException(404, f"source {source_id} does not exist")
    meta = {"source_id": source_id, "source": source.name or f"source {source_id}"}
    if format == "json":
        series = samples_in_range(session, source_id)
        return JSONResponse(motions_to_dict(series, meta))
    lines = _csv_lines(request.app.state.sessions, source_id, meta)
    filename = f"source-{source_id}-motions.csv"
    return StreamingResponse(lines, media_type="text/csv",
                             headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def _csv_lines(sessions: sessionmaker[Session], source_id: int, meta: dict) -> Iterator[str]:
    """Header (and metadata comments) once, then the rows, CSV_WINDOW_S of time per query."""
    with session_scope(sessions) as session:
        span = time_span(session, source_id)
        first = samples_in_range(session, source_id, None, None if span is None
                                 else span[0] + CSV_WINDOW_S)
    yield from motions_to_csv_lines(first, meta)
    if span is None:
        return
    t0_s = span[0] + CSV_WINDOW_S
    while t0_s <= span[1]:
        with session_scope(sessions) as session:
            window = samples_in_range(session, source_id, t0_s, t0_s + CSV_WINDOW_S)
        rows = motions_to_csv_lines(replace(window, meta={}))
        next(rows)  # the header, written once above
        yield from rows
        t0_s += CSV_WINDOW_S
