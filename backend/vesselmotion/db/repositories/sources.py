"""Sources: recorded videos and live streams bound to a berth, camera and vessel."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..models import SOURCE_STATUSES, ProcessingJob, Source
from . import jobs
from ._paging import Page, Sort, paged

__all__ = ["SourceSpec", "SourceFilter", "create_source", "get_source", "list_sources",
           "set_source_status", "delete_source", "create_recording", "page_sources",
           "latest_job", "active_jobs", "SOURCE_SORTS"]

#: Columns a source listing may be sorted by.
SOURCE_SORTS = {"id": Source.id, "name": Source.name, "created_at": Source.created_at,
                "status": Source.status, "kind": Source.kind}


@dataclass(frozen=True)
class SourceSpec:
    """What a new source is: ``kind`` "recording" (``uri`` = path) or "stream" (URL)."""

    kind: str
    berth_id: int
    camera_id: int
    vessel_id: int
    uri: str
    name: str | None = None
    seed: dict[str, Any] | None = None
    fps: float | None = None


@dataclass(frozen=True)
class SourceFilter:
    """Which sources a listing holds (None: any)."""

    berth_id: int | None = None
    camera_id: int | None = None
    vessel_id: int | None = None
    kind: str | None = None
    status: str | None = None


def page_sources(session: Session, where: SourceFilter, sort: str = "created_at",
                 descending: bool = True, limit: int = 50, offset: int = 0) -> Page[Source]:
    """One page of sources matching ``where``; ``sort`` one of SOURCE_SORTS."""
    query = select(Source)
    for column, value in ((Source.berth_id, where.berth_id), (Source.camera_id, where.camera_id),
                          (Source.vessel_id, where.vessel_id), (Source.kind, where.kind),
                          (Source.status, where.status)):
        if value is not None:
            query = query.where(column == value)
    return paged(session, query, Source.id, Sort(SOURCE_SORTS[sort], descending), limit, offset)


def latest_job(session: Session, source_id: int) -> ProcessingJob | None:
    """The source's most recent processing job, or None (streams have none)."""
    return session.scalar(select(ProcessingJob).where(ProcessingJob.source_id == source_id)
                          .order_by(ProcessingJob.id.desc()).limit(1))


def active_jobs(session: Session, source_id: int) -> int:
    """How many of the source's jobs are queued or running."""
    return int(session.scalar(select(func.count()).select_from(ProcessingJob).where(
        ProcessingJob.source_id == source_id,
        ProcessingJob.status.in_(("queued", "running")))) or 0)


def create_source(session: Session, spec: SourceSpec) -> Source:
    """Add a source (status "new")."""
    source = Source(kind=spec.kind, berth_id=spec.berth_id, camera_id=spec.camera_id,
                    vessel_id=spec.vessel_id, uri=spec.uri, name=spec.name, seed=spec.seed,
                    fps=spec.fps, status="new")
    session.add(source)
    session.flush()
    return source


def get_source(session: Session, source_id: int) -> Source | None:
    """The source with this id, or None."""
    return session.get(Source, source_id)


def list_sources(session: Session, berth_id: int | None = None) -> list[Source]:
    """Sources (of one berth, or all), newest first."""
    query = select(Source).order_by(Source.id.desc())
    if berth_id is not None:
        query = query.where(Source.berth_id == berth_id)
    return list(session.scalars(query))


def set_source_status(session: Session, source_id: int, status: str) -> Source | None:
    """Change a source's status (one of SOURCE_STATUSES); None when it does not exist."""
    if status not in SOURCE_STATUSES:
        raise ValueError(f"source status must be one of {SOURCE_STATUSES}, got {status!r}")
    source = session.get(Source, source_id)
    if source is not None:
        source.status = status
        session.flush()
    return source


def delete_source(session: Session, source_id: int) -> bool:
    """Delete a source with its jobs and motion samples; False when it does not exist."""
    source = session.get(Source, source_id)
    if source is None:
        return False
    session.delete(source)
    session.flush()
    return True


def create_recording(session: Session, spec: SourceSpec, job_config: dict[str, Any],
                     frames_total: int, bounds: Sequence[tuple[int, int]]
                     ) -> tuple[Source, ProcessingJob]:
    """A recording source with its queued processing job cut into ``bounds`` ranges."""
    if spec.kind != "recording":
        raise ValueError(f"a recording's kind is 'recording', got {spec.kind!r}")
    source = create_source(session, spec)
    job = jobs.create_job(session, source.id, frames_total=frames_total)
    job.config = dict(job_config)
    jobs.create_planned_ranges(session, job.id, bounds)
    session.flush()
    return source, job
