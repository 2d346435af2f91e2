"""Alarm events: transitions of a berth's alarm state per DOF, their acknowledgement, queries."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from datetime import datetime

from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session

from ...motion.series import DOFS
from ..models import AlarmEvent
from ._dialect import insert_ignoring_conflicts

__all__ = ["EventSpec", "EventQuery", "record_event", "get_event", "list_events",
           "latest_events", "acknowledge_event", "delete_source_events"]


@dataclass(frozen=True)
class EventSpec:
    """A transition of the alarm state of one DOF at a berth (see ``models.AlarmEvent``)."""

    berth_id: int
    dof: str
    from_state: str
    to_state: str
    statistic: str
    value: float | None
    threshold: float | None
    criterion: float
    window_s: float
    t_s: float
    at: datetime
    origin: str = "live"
    source_id: int | None = None


@dataclass(frozen=True)
class EventQuery:
    """Filters of :func:`list_events`; None = any. ``since <= at < until``."""

    berth_id: int | None = None
    dof: str | None = None
    state: str | None = None
    origin: str | None = None
    source_id: int | None = None
    since: datetime | None = None
    until: datetime | None = None
    limit: int = 100
    offset: int = 0


def record_event(session: Session, spec: EventSpec) -> AlarmEvent | None:
    """Store a transition; None when the source has one for this DOF and time already."""
    statement = insert_ignoring_conflicts(session, AlarmEvent.__table__,
                                          ["source_id", "dof", "t_s"])
    new_id = session.execute(statement.values(**asdict(spec)).returning(AlarmEvent.id)
                             ).scalar_one_or_none()
    return None if new_id is None else session.get(AlarmEvent, new_id)


def get_event(session: Session, event_id: int) -> AlarmEvent | None:
    """The event with this id, or None."""
    return session.get(AlarmEvent, event_id)


def _filtered(query, q: EventQuery):  # noqa: ANN001, ANN202 - a Select
    e = AlarmEvent
    for column, value in ((e.berth_id, q.berth_id), (e.dof, q.dof), (e.to_state, q.state),
                          (e.origin, q.origin), (e.source_id, q.source_id)):
        if value is not None:
            query = query.where(column == value)
    if q.since is not None:
        query = query.where(e.at >= q.since)
    if q.until is not None:
        query = query.where(e.at < q.until)
    return query


def list_events(session: Session, q: EventQuery = EventQuery()) -> tuple[list[AlarmEvent], int]:
    """Events matching ``q``, newest first, one page of them; and how many match in all."""
    total = session.scalar(_filtered(select(func.count()).select_from(AlarmEvent), q)) or 0
    page = (_filtered(select(AlarmEvent), q)
            .order_by(AlarmEvent.at.desc(), AlarmEvent.id.desc())
            .limit(q.limit).offset(q.offset))
    return list(session.scalars(page)), int(total)


def latest_events(session: Session, berth_id: int, origin: str = "live",
                  dofs: Iterable[str] = DOFS) -> dict[str, AlarmEvent]:
    """The newest event of each DOF of a berth (DOFs without any are left out)."""
    out = {}
    for dof in dofs:
        query = (select(AlarmEvent)
                 .where(AlarmEvent.berth_id == berth_id, AlarmEvent.origin == origin,
                        AlarmEvent.dof == dof)
                 .order_by(AlarmEvent.at.desc(), AlarmEvent.id.desc()).limit(1))
        event = session.scalars(query).first()
        if event is not None:
            out[dof] = event
    return out


def acknowledge_event(session: Session, event_id: int, user_id: int | None, by: str,
                      note: str, at: datetime) -> bool:
    """Record who acknowledged an event, when and why; False when it already was.

    A conditional update: of two operators acknowledging at once, exactly one succeeds.
    """
    statement = (update(AlarmEvent)
                 .where(AlarmEvent.id == event_id, AlarmEvent.ack_at.is_(None))
                 .values(acknowledged_by=user_id, ack_by=by, ack_note=note, ack_at=at)
                 .execution_options(synchronize_session=False))
    done = session.execute(statement).rowcount == 1
    if done:
        event = session.get(AlarmEvent, event_id)
        if event is not None:
            session.refresh(event)
    return done


def delete_source_events(session: Session, source_id: int) -> int:
    """Remove the events of one source (a recording about to be judged again); how many."""
    result = session.execute(delete(AlarmEvent).where(AlarmEvent.source_id == source_id)
                             .execution_options(synchronize_session=False))
    return int(result.rowcount)
