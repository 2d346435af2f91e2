"""Alarm rules and alarm events (state changes and their acknowledgement)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from ..base import utcnow
from ..models import AlarmEvent, AlarmRule

__all__ = ["RuleSpec", "EventSpec", "create_rule", "list_rules", "set_rule_enabled",
           "record_event", "list_events", "acknowledge_event"]


@dataclass(frozen=True)
class RuleSpec:
    """A rule: ``statistic`` of ``dof`` over ``window_s`` s against ``threshold`` (m or deg)."""

    berth_id: int
    dof: str
    statistic: str
    window_s: float
    threshold: float
    warning_fraction: float = 0.8
    name: str | None = None


@dataclass(frozen=True)
class EventSpec:
    """A transition of the alarm state of one dof at a berth."""

    berth_id: int
    dof: str
    from_state: str
    to_state: str
    value: float
    threshold: float
    at: datetime
    rule_id: int | None = None
    source_id: int | None = None


def create_rule(session: Session, spec: RuleSpec) -> AlarmRule:
    """Add an alarm rule (enabled)."""
    if not 0 < spec.warning_fraction <= 1 or spec.window_s <= 0:
        raise ValueError(f"need 0 < warning_fraction <= 1 and window_s > 0, got "
                         f"{spec.warning_fraction} and {spec.window_s}")
    rule = AlarmRule(berth_id=spec.berth_id, dof=spec.dof, statistic=spec.statistic,
                     window_s=spec.window_s, threshold=spec.threshold,
                     warning_fraction=spec.warning_fraction, name=spec.name, enabled=True)
    session.add(rule)
    session.flush()
    return rule


def list_rules(session: Session, berth_id: int, enabled_only: bool = False) -> list[AlarmRule]:
    """The rules of a berth, oldest first."""
    query = select(AlarmRule).where(AlarmRule.berth_id == berth_id)
    if enabled_only:
        query = query.where(AlarmRule.enabled.is_(True))
    return list(session.scalars(query.order_by(AlarmRule.id)))


def set_rule_enabled(session: Session, rule_id: int, enabled: bool) -> AlarmRule | None:
    """Enable or disable a rule; None when it does not exist."""
    rule = session.get(AlarmRule, rule_id)
    if rule is not None:
        rule.enabled = enabled
        session.flush()
    return rule


def record_event(session: Session, spec: EventSpec) -> AlarmEvent:
    """Store an alarm state change."""
    event = AlarmEvent(berth_id=spec.berth_id, dof=spec.dof, from_state=spec.from_state,
                       to_state=spec.to_state, value=spec.value, threshold=spec.threshold,
                       at=spec.at, rule_id=spec.rule_id, source_id=spec.source_id)
    session.add(event)
    session.flush()
    return event


def list_events(session: Session, berth_id: int, since: datetime | None = None,
                until: datetime | None = None, limit: int = 1000) -> list[AlarmEvent]:
    """Events of a berth with ``since <= at < until``, newest first, at most ``limit``."""
    query = select(AlarmEvent).where(AlarmEvent.berth_id == berth_id)
    if since is not None:
        query = query.where(AlarmEvent.at >= since)
    if until is not None:
        query = query.where(AlarmEvent.at < until)
    query = query.order_by(AlarmEvent.at.desc(), AlarmEvent.id.desc()).limit(limit)
    return list(session.scalars(query))


def acknowledge_event(session: Session, event_id: int, user_id: int | None, note: str | None,
                      at: datetime | None = None) -> AlarmEvent | None:
    """Record who acknowledged an event, when and why; None when it does not exist."""
    event = session.get(AlarmEvent, event_id)
    if event is not None:
        event.acknowledged_by, event.ack_note, event.ack_at = user_id, note, at or utcnow()
        session.flush()
    return event
