"""Alarm events: the transitions of a berth's alarm state per DOF (or its under-keel
clearance, ``dof`` = ``ukc``), and their acknowledgement.

A berth's criteria live on the berth (``criteria_preset``, ``criteria_overrides``,
``alarm_settings``: see ``vesselmotion.workers.alarm_store``); this table keeps what the
alarm state machines decided. ``origin`` tells a live stream's events (the berth's current
state) from those of a processed recording (judged on the recording's own time axis).
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import ForeignKey, Index, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from ...criteria.machine import ALARM_STATES
from ...criteria.ukc import ALARM_CHANNELS
from ..base import Base, BigId
from ._checks import one_of

__all__ = ["ALARM_STATES", "EVENT_ORIGINS", "AlarmEvent"]

EVENT_ORIGINS = ("live", "recording")


class AlarmEvent(Base):
    """A transition of one berth's alarm state for one DOF, and who acknowledged it.

    ``dof`` is a DOF or ``ukc`` (the under-keel clearance: ``statistic`` ``minimum``, the
    least UKC over the window, ``criterion`` the threshold; ``criteria.ukc``).
    ``value``, ``threshold`` and ``criterion`` are prototype values (m or deg) of
    ``statistic`` over a window of ``window_s`` prototype seconds; ``value`` and
    ``threshold`` are NULL for ``no_data``. ``t_s`` is the time on the source's clock
    (POSIX seconds for a live stream, seconds into the video for a recording); ``at`` the
    same instant in UTC (for a recording: its upload time plus ``t_s``).
    ``ack_by`` keeps the acknowledging user's e-mail as it was (the user may go later).
    """

    __tablename__ = "alarm_events"
    __table_args__ = (
        one_of("dof", ALARM_CHANNELS),
        one_of("from_state", ALARM_STATES),
        one_of("to_state", ALARM_STATES),
        one_of("origin", EVENT_ORIGINS),
        Index("ix_alarm_events_berth_id_at", "berth_id", "at"),
        # One transition per DOF and instant of a source: a re-evaluated recording or a
        # re-sent batch adds nothing.
        UniqueConstraint("source_id", "dof", "t_s"),
    )

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    berth_id: Mapped[int] = mapped_column(ForeignKey("berths.id", ondelete="CASCADE"))
    source_id: Mapped[int | None] = mapped_column(
        ForeignKey("sources.id", ondelete="SET NULL"), index=True)
    origin: Mapped[str] = mapped_column(String(16))
    dof: Mapped[str] = mapped_column(String(8))
    from_state: Mapped[str] = mapped_column(String(16))
    to_state: Mapped[str] = mapped_column(String(16))
    statistic: Mapped[str] = mapped_column(String(32))
    value: Mapped[float | None]
    threshold: Mapped[float | None]
    criterion: Mapped[float]
    window_s: Mapped[float]
    t_s: Mapped[float]
    at: Mapped[datetime]
    acknowledged_by: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    ack_by: Mapped[str | None] = mapped_column(String(320))
    ack_note: Mapped[str | None] = mapped_column(Text)
    ack_at: Mapped[datetime | None]
