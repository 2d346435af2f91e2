"""Request and response bodies of the recordings and jobs endpoints (/api/v1)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, Json, field_validator

from ..db.models import ProcessingJob
from ..vision.labelling import LabellingConfig

__all__ = ["RecordingForm", "JobLinks", "RangeOut", "JobOut", "RecordingAccepted", "job_out",
           "links", "API_PREFIX", "MAX_RANGES"]

API_PREFIX = "/api/v1"
#: Most ranges a recording may be cut into.
MAX_RANGES = 256


class RecordingForm(BaseModel):
    """The text fields of ``POST /api/v1/recordings`` (besides the ``file`` part).

    ``seed`` is a seed.json document as text (omit it to find cuboid targets unaided);
    ``viewing_side`` as ``vesselmotion process --viewing-side``; ``ranges`` how many parts
    workers may share (default: one per minute of video at 25 frames/s).
    """

    model_config = ConfigDict(extra="forbid")

    berth_id: int
    camera_id: int
    vessel_id: int
    seed: Json[dict[str, Any]] | None = None
    viewing_side: str = ""
    ranges: int | None = Field(default=None, ge=1, le=MAX_RANGES)
    name: str | None = Field(default=None, max_length=200)

    @field_validator("viewing_side")
    @classmethod
    def _side(cls, value: str) -> str:
        LabellingConfig(viewing_side=value)  # raises ValueError with the accepted words
        return value


class JobLinks(BaseModel):
    """Where to follow, steer and read a job."""

    job: str
    cancel: str
    retry: str
    motions: str


class RangeOut(BaseModel):
    """Frames ``[start_frame, end_frame)`` of a job and their state."""

    start_frame: int
    end_frame: int
    status: str
    attempts: int


class JobOut(BaseModel):
    """A processing job: counters in frames, ``fps`` in frames/s, ``eta_s`` in seconds.

    ``frames_lost`` counts frames without a measurement other than those before the seed.
    """

    id: int
    source_id: int
    status: str
    frames_total: int | None
    frames_done: int
    frames_lost: int
    fps: float | None
    eta_s: float | None
    error: str | None
    reference_frame: int | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    ranges: list[RangeOut]
    links: JobLinks


class RecordingAccepted(BaseModel):
    """The answer to an accepted upload (202): what was stored and where to follow it.

    ``frames_total`` is counted in the file; ``frames_declared`` is what its container
    header says (they differ for a truncated file).
    """

    source_id: int
    job_id: int
    status: str
    frames_total: int
    frames_declared: int
    fps: float
    ranges: list[tuple[int, int]]
    warnings: list[str]
    links: JobLinks


def links(job_id: int, source_id: int) -> JobLinks:
    """The URLs of a job."""
    base = f"{API_PREFIX}/jobs/{job_id}"
    return JobLinks(job=base, cancel=f"{base}/cancel", retry=f"{base}/retry",
                    motions=f"{API_PREFIX}/sources/{source_id}/motions.csv")


def job_out(job: ProcessingJob) -> JobOut:
    """The response body of a job (ranges loaded from the job)."""
    eta_s = None
    if job.status == "running" and job.fps and job.frames_total is not None:
        eta_s = max(job.frames_total - job.frames_done, 0) / job.fps
    reference = job.reference or {}
    return JobOut(
        id=job.id, source_id=job.source_id, status=job.status, frames_total=job.frames_total,
        frames_done=job.frames_done, frames_lost=job.frames_lost, fps=job.fps, eta_s=eta_s,
        error=job.error, reference_frame=reference.get("frame"), created_at=job.created_at,
        started_at=job.started_at, finished_at=job.finished_at,
        ranges=[RangeOut(start_frame=r.start_frame, end_frame=r.end_frame, status=r.status,
                         attempts=r.attempts) for r in job.ranges],
        links=links(job.id, job.source_id))
