"""Motion samples: one row per measured (or lost) frame of a source.

Units as in the motions file: t_s [s], surge/sway/heave [m], roll/pitch/yaw [deg],
rms_px [px]. A frame without a measurement has NULL motions and a status other than "ok".
"""

from __future__ import annotations

from sqlalchemy import ForeignKey, Index, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from ..base import Base, BigId


class MotionSample(Base):
    """Six motions of one frame. Unique on (source_id, frame): re-sent batches are no-ops."""

    __tablename__ = "motion_samples"
    __table_args__ = (
        UniqueConstraint("source_id", "frame"),
        # Range reads are "this source, t0 <= t < t1" ordered by t.
        Index("ix_motion_samples_source_id_t_s", "source_id", "t_s"),
    )

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    source_id: Mapped[int] = mapped_column(ForeignKey("sources.id", ondelete="CASCADE"))
    frame: Mapped[int]
    t_s: Mapped[float]
    surge: Mapped[float | None]
    sway: Mapped[float | None]
    heave: Mapped[float | None]
    roll: Mapped[float | None]
    pitch: Mapped[float | None]
    yaw: Mapped[float | None]
    rms_px: Mapped[float | None]
    n_points: Mapped[int] = mapped_column(default=0, server_default="0")
    status: Mapped[str] = mapped_column(String(32))
