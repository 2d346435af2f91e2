"""Bodies of ``/api/v1/sources``."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict

from ...db.models import ProcessingJob, Source
from .common import API_PREFIX

__all__ = ["SourceOut", "SourceDetail", "SourceLinks", "SampleSpan", "JobSummary",
           "SourceSort", "source_out", "source_links", "job_summary"]

SourceSort = Literal["created_at", "-created_at", "id", "-id", "name", "-name", "status",
                     "-status", "kind", "-kind"]


class SourceLinks(BaseModel):
    """Where to read a source's motions (see the motions endpoints)."""

    motions: str
    csv: str
    parquet: str
    statistics: str
    spectrum: str


class SourceOut(BaseModel):
    """A recording (``name``: by default the file name it was uploaded with; the server's
    path is never shown) or a live stream (``url``, never with its log-in). ``fps``:
    frames/s."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": 12, "kind": "recording", "name": "run 3, head seas", "berth_id": 1,
         "camera_id": 3, "vessel_id": 2, "status": "ready", "fps": 25.0, "url": None,
         "created_at": "2025-06-01T12:00:00Z",
         "links": {"motions": "/api/v1/sources/12/motions?points=2000",
                   "csv": "/api/v1/sources/12/motions.csv",
                   "parquet": "/api/v1/sources/12/motions.parquet",
                   "statistics": "/api/v1/sources/12/statistics",
                   "spectrum": "/api/v1/sources/12/spectrum"}}]})
    id: int
    kind: str
    name: str | None
    berth_id: int
    camera_id: int
    vessel_id: int
    status: str
    fps: float | None
    url: str | None
    created_at: datetime
    links: SourceLinks


class SampleSpan(BaseModel):
    """The stored samples: how many, and the first and last times (s, the source's clock)."""

    n_samples: int
    t_first_s: float | None
    t_last_s: float | None


class JobSummary(BaseModel):
    """The source's latest processing job."""

    id: int
    status: str
    frames_total: int | None
    frames_done: int
    frames_lost: int
    link: str


class SourceDetail(SourceOut):
    """A source with its samples' span and its latest job (recordings)."""

    samples: SampleSpan
    job: JobSummary | None


def source_links(source_id: int) -> SourceLinks:
    """The URLs of a source's motions."""
    base = f"{API_PREFIX}/sources/{source_id}"
    return SourceLinks(motions=f"{base}/motions?points=2000", csv=f"{base}/motions.csv",
                       parquet=f"{base}/motions.parquet", statistics=f"{base}/statistics",
                       spectrum=f"{base}/spectrum")


def source_out(source: Source) -> dict:
    """The fields of SourceOut for a source row (as a dict, to extend for SourceDetail)."""
    return dict(id=source.id, kind=source.kind, name=source.name, berth_id=source.berth_id,
                camera_id=source.camera_id, vessel_id=source.vessel_id, status=source.status,
                fps=source.fps,
                url=None if source.kind == "recording" else source.uri,
                created_at=source.created_at,
                links=source_links(source.id))


def job_summary(job: ProcessingJob | None) -> JobSummary | None:
    """The summary of a job row."""
    if job is None:
        return None
    return JobSummary(id=job.id, status=job.status, frames_total=job.frames_total,
                      frames_done=job.frames_done, frames_lost=job.frames_lost,
                      link=f"{API_PREFIX}/jobs/{job.id}")
