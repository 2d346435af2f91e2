"""Alarm rules of a berth and the state changes (events) they produced."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, ForeignKey, Index, String, Text, true
from sqlalchemy.orm import Mapped, mapped_column

from ...motion.series import DOFS
from ..base import Base, BigId, utcnow
from ._checks import one_of

ALARM_STATES = ("normal", "warning", "alarm")


class AlarmRule(Base):
    """``statistic`` of ``dof`` over a sliding ``window_s`` compared with ``threshold``.

    The rule warns at ``warning_fraction * threshold`` and alarms at ``threshold`` (units
    of the dof: m or deg). ``statistic`` names one of the criteria package's statistics.
    """

    __tablename__ = "alarm_rules"
    __table_args__ = (one_of("dof", DOFS),)

    id: Mapped[int] = mapped_column(primary_key=True)
    berth_id: Mapped[int] = mapped_column(ForeignKey("berths.id", ondelete="CASCADE"), index=True)
    name: Mapped[str | None] = mapped_column(String(200))
    dof: Mapped[str] = mapped_column(String(8))
    statistic: Mapped[str] = mapped_column(String(32))
    window_s: Mapped[float]
    threshold: Mapped[float]
    warning_fraction: Mapped[float] = mapped_column(default=0.8)
    enabled: Mapped[bool] = mapped_column(Boolean, default=True, server_default=true())
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class AlarmEvent(Base):
    """A transition of a berth's alarm state for one dof, and its acknowledgement."""

    __tablename__ = "alarm_events"
    __table_args__ = (
        one_of("dof", DOFS),
        one_of("from_state", ALARM_STATES),
        one_of("to_state", ALARM_STATES),
        Index("ix_alarm_events_berth_id_at", "berth_id", "at"),
    )

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    berth_id: Mapped[int] = mapped_column(ForeignKey("berths.id", ondelete="CASCADE"))
    rule_id: Mapped[int | None] = mapped_column(
        ForeignKey("alarm_rules.id", ondelete="SET NULL"), index=True)
    source_id: Mapped[int | None] = mapped_column(
        ForeignKey("sources.id", ondelete="SET NULL"), index=True)
    dof: Mapped[str] = mapped_column(String(8))
    from_state: Mapped[str] = mapped_column(String(16))
    to_state: Mapped[str] = mapped_column(String(16))
    value: Mapped[float]
    threshold: Mapped[float]
    at: Mapped[datetime]
    acknowledged_by: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", ondelete="SET NULL"), index=True)
    ack_note: Mapped[str | None] = mapped_column(Text)
    ack_at: Mapped[datetime | None]
