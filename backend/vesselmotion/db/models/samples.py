"""Motion samples: one row per measured (or lost) frame of a source.

Units as in the motions file: t_s [s], surge/sway/heave [m], roll/pitch/yaw [deg],
rms_px [px]. A frame without a measurement has NULL motions and a status other than "ok".
"""

from __future__ import annotations

from sqlalchemy import BigInteger, ForeignKey, Index, SmallInteger, String, UniqueConstraint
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


class MotionSampleBlock(Base):
    """Summary of a source's samples over one time block (a plot's min/max pyramid).

    Block ``block`` of ``level`` covers ``[block * L, (block + 1) * L)`` seconds of
    ``t_s`` with ``L = BLOCK_LEVELS_S[level]``. Kept up to date by every sample write
    (``db.repositories.samples.insert_samples``), recomputed from the stored rows of the
    blocks a write touched, so that it always equals what a full read would give: rows,
    measured rows, first/last times, the hull of the gaps inside the block and per motion
    the minimum and maximum of the measured samples with their times (see
    ``vesselmotion.analysis.downsample.summarise_blocks``). Units as MotionSample.
    """

    __tablename__ = "motion_sample_blocks"

    source_id: Mapped[int] = mapped_column(
        ForeignKey("sources.id", ondelete="CASCADE"), primary_key=True)
    level: Mapped[int] = mapped_column(SmallInteger, primary_key=True, autoincrement=False)
    block: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=False)
    n_rows: Mapped[int]
    n_valid: Mapped[int]
    t_first_s: Mapped[float]
    t_last_s: Mapped[float]
    valid_first_s: Mapped[float | None]
    valid_last_s: Mapped[float | None]
    gap_start_s: Mapped[float | None]
    gap_end_s: Mapped[float | None]
    gap_longest_s: Mapped[float | None]
    surge_min: Mapped[float | None]
    surge_max: Mapped[float | None]
    surge_t_min_s: Mapped[float | None]
    surge_t_max_s: Mapped[float | None]
    sway_min: Mapped[float | None]
    sway_max: Mapped[float | None]
    sway_t_min_s: Mapped[float | None]
    sway_t_max_s: Mapped[float | None]
    heave_min: Mapped[float | None]
    heave_max: Mapped[float | None]
    heave_t_min_s: Mapped[float | None]
    heave_t_max_s: Mapped[float | None]
    roll_min: Mapped[float | None]
    roll_max: Mapped[float | None]
    roll_t_min_s: Mapped[float | None]
    roll_t_max_s: Mapped[float | None]
    pitch_min: Mapped[float | None]
    pitch_max: Mapped[float | None]
    pitch_t_min_s: Mapped[float | None]
    pitch_t_max_s: Mapped[float | None]
    yaw_min: Mapped[float | None]
    yaw_max: Mapped[float | None]
    yaw_t_min_s: Mapped[float | None]
    yaw_t_max_s: Mapped[float | None]


#: Block lengths of the levels, seconds (level 0 = 1 s).
BLOCK_LEVELS_S = (1.0, 10.0, 100.0)
