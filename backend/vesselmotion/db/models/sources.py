"""Sources (recorded videos and live streams) and the jobs that process them.

A job is cut into ``job_ranges`` of frames so that several workers can share it and a
killed worker's range can be leased again (the embedded brokers never redeliver a task,
so resumability lives in these rows, not in the queue).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, CheckConstraint, ForeignKey, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from ..base import Base, utcnow
from ._checks import one_of

SOURCE_KINDS = ("recording", "stream")
SOURCE_STATUSES = ("new", "processing", "ready", "failed", "live", "stopped")
JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled")
RANGE_STATUSES = ("pending", "leased", "done", "failed")


class Source(Base):
    """A recorded video (``uri`` = path) or a live stream (``uri`` = URL, no credentials).

    ``seed`` is a seed.json document (where each target's points are in one frame).
    """

    __tablename__ = "sources"
    __table_args__ = (one_of("kind", SOURCE_KINDS), one_of("status", SOURCE_STATUSES))

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))
    name: Mapped[str | None] = mapped_column(String(200))
    berth_id: Mapped[int] = mapped_column(
        ForeignKey("berths.id", ondelete="RESTRICT"), index=True)
    camera_id: Mapped[int] = mapped_column(
        ForeignKey("cameras.id", ondelete="RESTRICT"), index=True)
    vessel_id: Mapped[int] = mapped_column(
        ForeignKey("vessels.id", ondelete="RESTRICT"), index=True)
    uri: Mapped[str] = mapped_column(Text)
    seed: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(16), default="new")
    fps: Mapped[float | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    jobs: Mapped[list[ProcessingJob]] = relationship(
        back_populates="source", cascade="all, delete-orphan", passive_deletes=True,
        order_by="ProcessingJob.id")


class ProcessingJob(Base):
    """One run of the measuring pipeline over a source; counters are frames.

    ``config`` is what the job runs with, fixed when it is created (the camera.json and
    vessel.json documents, seed, viewing side, batch and lease sizes: see
    ``vesselmotion.workers.job_runner.JobConfig``); ``reference`` the pose every range's
    motions are measured from, stored by the first worker that starts the job
    (``vesselmotion.ingest.range_start.ReferencePose.to_dict``).
    """

    __tablename__ = "processing_jobs"
    __table_args__ = (one_of("status", JOB_STATUSES),)

    id: Mapped[int] = mapped_column(primary_key=True)
    source_id: Mapped[int] = mapped_column(
        ForeignKey("sources.id", ondelete="CASCADE"), index=True)
    status: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    frames_total: Mapped[int | None]
    frames_done: Mapped[int] = mapped_column(default=0, server_default="0")
    frames_lost: Mapped[int] = mapped_column(default=0, server_default="0")
    fps: Mapped[float | None]
    error: Mapped[str | None] = mapped_column(Text)
    config: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True))
    reference: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)

    source: Mapped[Source] = relationship(back_populates="jobs")
    ranges: Mapped[list[JobRange]] = relationship(
        back_populates="job", cascade="all, delete-orphan", passive_deletes=True,
        order_by="JobRange.start_frame")


class JobRange(Base):
    """Frames ``[start_frame, end_frame)`` of a job, leased by one worker at a time."""

    __tablename__ = "job_ranges"
    __table_args__ = (
        UniqueConstraint("job_id", "start_frame"),
        one_of("status", RANGE_STATUSES),
        CheckConstraint("start_frame < end_frame", name="frames_ordered"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("processing_jobs.id", ondelete="CASCADE"))
    start_frame: Mapped[int]
    end_frame: Mapped[int]
    status: Mapped[str] = mapped_column(String(16), default="pending")
    lease_owner: Mapped[str | None] = mapped_column(String(200))
    lease_expires_at: Mapped[datetime | None]
    attempts: Mapped[int] = mapped_column(default=0, server_default="0")

    job: Mapped[ProcessingJob] = relationship(back_populates="ranges")
