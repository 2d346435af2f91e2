"""Sources (recordings and live streams): list, read, delete (``/api/v1/sources``).

Recordings are created by ``POST /api/v1/recordings``, streams by ``POST /api/v1/streams``.
Deleting a source (admins) deletes its jobs, its motion samples and, for a recording, the
video file; a live stream must be stopped first and a queued or running job cancelled
first (409).
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, HTTPException, Query, Request, Response
from sqlalchemy.orm import Session

from ...db.models import SOURCE_KINDS, SOURCE_STATUSES, Source
from ...db.repositories import sample_blocks
from ...db.repositories import sources as repo
from ...db.repositories.samples import time_span
from ...db.session import session_scope
from ..access import AdminDep, ViewerDep
from ..deps import SessionDep
from ..schemas.common import API_PREFIX, MAX_ID, Id, Limit, Offset, Page, split_sort
from ..schemas.sources import (SampleSpan, SourceDetail, SourceOut, SourceSort, job_summary,
                               source_out)

__all__ = ["router", "found_source"]

router = APIRouter(prefix=f"{API_PREFIX}/sources", tags=["sources"])

_NOT_FOUND = {404: {"description": "No source with this id"}}


def found_source(session: Session, source_id: int) -> Source:
    """The source, or 404."""
    source = repo.get_source(session, source_id)
    if source is None:
        raise HTTPException(404, f"source {source_id} does not exist")
    return source


@router.get("", response_model=Page[SourceOut])
def list_sources(
        session: SessionDep, principal: ViewerDep, limit: Limit = 50, offset: Offset = 0,
        sort: SourceSort = "-created_at",
        berth_id: int | None = Query(None, ge=1, le=MAX_ID, description="Only this berth's."),
        camera_id: int | None = Query(None, ge=1, le=MAX_ID, description="Only this camera's."),
        vessel_id: int | None = Query(None, ge=1, le=MAX_ID, description="Only this vessel's."),
        kind: str | None = Query(None, pattern=f"^({'|'.join(SOURCE_KINDS)})$",
                                 description="recording or stream."),
        status: str | None = Query(None, pattern=f"^({'|'.join(SOURCE_STATUSES)})$",
                                   description=f"One of {', '.join(SOURCE_STATUSES)}."),
) -> Page[SourceOut]:
    """Sources, newest first by default, filtered and a page at a time."""
    column, descending = split_sort(sort)
    where = repo.SourceFilter(berth_id, camera_id, vessel_id, kind, status)
    page = repo.page_sources(session, where, column, descending, limit, offset)
    return Page[SourceOut](items=[SourceOut(**source_out(s)) for s in page.items],
                           total=page.total, limit=limit, offset=offset)


@router.get("/{source_id}", response_model=SourceDetail, responses=_NOT_FOUND)
def get_source(source_id: Id, session: SessionDep, principal: ViewerDep) -> SourceDetail:
    """One source, with how many samples it holds over which times, and its latest job."""
    source = found_source(session, source_id)
    span = time_span(session, source_id)
    # Every row lies in exactly one block of the coarsest level: their sum is the count.
    n = sample_blocks.rows_estimate(session.connection(), source_id, None, None)
    samples = SampleSpan(n_samples=n, t_first_s=span[0] if span else None,
                         t_last_s=span[1] if span else None)
    return SourceDetail(**source_out(source), samples=samples,
                        job=job_summary(repo.latest_job(session, source_id)))


def _recording_file(request: Request, source: Source) -> Path | None:
    """The recording's video when it lies in the server's recordings folder."""
    if source.kind != "recording":
        return None
    folder = (Path(request.app.state.settings.data_dir) / "recordings").resolve()
    path = Path(source.uri).resolve()
    return path if path.parent == folder else None


@router.delete("/{source_id}", status_code=204, response_class=Response,
               responses={**_NOT_FOUND, 409: {"description": "A live stream, or a job running"}})
def delete_source(source_id: Id, request: Request, principal: AdminDep) -> Response:
    """Delete a source with its jobs, samples and (recordings) video file."""
    with session_scope(request.app.state.sessions) as session:
        source = found_source(session, source_id)
        if source.kind == "stream" and source.status == "live":
            raise HTTPException(409, f"stream {source_id} is live: stop it first "
                                     f"(POST {API_PREFIX}/streams/{source_id}/stop)")
        if repo.active_jobs(session, source_id):
            job = repo.latest_job(session, source_id)
            raise HTTPException(409, f"source {source_id} has a job in progress: cancel it "
                                     f"first (POST {API_PREFIX}/jobs/{job.id}/cancel)")
        video = _recording_file(request, source)
        repo.delete_source(session, source_id)
    if video is not None:
        video.unlink(missing_ok=True)
    return Response(status_code=204)
