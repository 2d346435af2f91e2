"""Webhook subscriptions, deliveries (one per event and subscription), attempts, allow-list.

Sending is claimed: :func:`claim_delivery` moves a due delivery to ``sending`` under a
lease (a conditional update, so of several workers exactly one wins) and opens its attempt
row in the same transaction; :func:`finish_attempt` records the outcome if the lease is
still this worker's. A claim whose worker died expires; the next claim marks the open
attempt ``interrupted`` and sends again.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import and_, delete, func, or_, select, update
from sqlalchemy.orm import Session

from ..base import utcnow
from ..models import WebhookAllowEntry, WebhookAttempt, WebhookDelivery, WebhookSubscription
from ._dialect import insert_ignoring_conflicts

__all__ = ["create_subscription", "get_subscription", "list_subscriptions",
           "update_subscription", "delete_subscription", "subscriptions_for", "set_active",
           "OutgoingEvent", "enqueue_delivery", "get_delivery", "list_deliveries", "attempts_of",
           "due_deliveries", "claim_delivery", "AttemptOutcome", "finish_attempt",
           "redeliver", "list_allow_entries", "add_allow_entry", "delete_allow_entry"]

_SUBSCRIPTION_FIELDS = frozenset({"url", "event_types", "berth_id", "description", "active",
                                  "disabled_reason"})


def create_subscription(session: Session, url: str, secret: str,
                        event_types: Iterable[str] = (), berth_id: int | None = None,
                        description: str | None = None) -> WebhookSubscription:
    """Subscribe ``url`` to events (``event_types`` empty = all; ``berth_id`` None = all)."""
    subscription = WebhookSubscription(url=url, secret=secret, event_types=list(event_types),
                                       berth_id=berth_id, description=description, active=True)
    session.add(subscription)
    session.flush()
    return subscription


def get_subscription(session: Session, subscription_id: int) -> WebhookSubscription | None:
    """The subscription with this id, or None."""
    return session.get(WebhookSubscription, subscription_id)


def list_subscriptions(session: Session, berth_id: int | None = None) -> list[WebhookSubscription]:
    """Every subscription (of one berth, when given), oldest first."""
    query = select(WebhookSubscription).order_by(WebhookSubscription.id)
    if berth_id is not None:
        query = query.where(WebhookSubscription.berth_id == berth_id)
    return list(session.scalars(query))


def update_subscription(session: Session, subscription_id: int,
                        **fields: Any) -> WebhookSubscription | None:
    """Change fields (url, event_types, berth_id, description, active, disabled_reason)."""
    unknown = set(fields) - _SUBSCRIPTION_FIELDS
    if unknown:
        raise ValueError(f"unknown subscription field(s) {', '.join(sorted(unknown))}")
    subscription = session.get(WebhookSubscription, subscription_id)
    if subscription is not None:
        for name, value in fields.items():
            setattr(subscription, name, list(value) if name == "event_types" else value)
        session.flush()
    return subscription


def delete_subscription(session: Session, subscription_id: int) -> bool:
    """Remove a subscription with its deliveries; False when it did not exist."""
    subscription = session.get(WebhookSubscription, subscription_id)
    if subscription is None:
        return False
    session.delete(subscription)
    session.flush()
    return True


def subscriptions_for(session: Session, berth_id: int | None,
                      event_type: str) -> list[WebhookSubscription]:
    """Active subscriptions that want ``event_type`` from this berth."""
    query = select(WebhookSubscription).where(WebhookSubscription.active.is_(True))
    if berth_id is not None:
        query = query.where(or_(WebhookSubscription.berth_id.is_(None),
                                WebhookSubscription.berth_id == berth_id))
    else:
        query = query.where(WebhookSubscription.berth_id.is_(None))
    # The type filter is applied here: JSON array containment differs between dialects.
    return [s for s in session.scalars(query.order_by(WebhookSubscription.id))
            if not s.event_types or event_type in s.event_types]


def set_active(session: Session, subscription_id: int, active: bool,
               reason: str | None = None) -> WebhookSubscription | None:
    """Enable or disable a subscription (e.g. after a 410 from the receiver)."""
    return update_subscription(session, subscription_id, active=active,
                               disabled_reason=None if active else reason)


@dataclass(frozen=True)
class OutgoingEvent:
    """An event to send: its id (stable: the ``webhook-id`` derives from it), type, JSON
    payload and the alarm event it announces (None for a test message)."""

    event_id: str
    event_type: str
    payload: dict[str, Any]
    alarm_event_id: int | None = None


def enqueue_delivery(session: Session, subscription_id: int, event: OutgoingEvent,
                     due_at: datetime) -> int | None:
    """Queue an event for a subscription: the delivery's id, None when queued before."""
    statement = insert_ignoring_conflicts(session, WebhookDelivery.__table__,
                                          ["subscription_id", "event_id"])
    statement = statement.values(
        subscription_id=subscription_id, event_id=event.event_id, event_type=event.event_type,
        payload=event.payload, status="pending", attempt=0, schedule_base=0,
        next_attempt_at=due_at, created_at=due_at, alarm_event_id=event.alarm_event_id)
    # RETURNING yields the new id, or no row when the conflict skipped the insert.
    return session.execute(statement.returning(WebhookDelivery.id)).scalar_one_or_none()


def get_delivery(session: Session, delivery_id: int) -> WebhookDelivery | None:
    """The delivery with this id, or None."""
    return session.get(WebhookDelivery, delivery_id)


def list_deliveries(session: Session, subscription_id: int, status: str | None = None,
                    limit: int = 50, offset: int = 0) -> tuple[list[WebhookDelivery], int]:
    """A subscription's deliveries, newest first (one page), and how many there are."""
    where = [WebhookDelivery.subscription_id == subscription_id]
    if status is not None:
        where.append(WebhookDelivery.status == status)
    total = session.scalar(select(func.count()).select_from(WebhookDelivery).where(*where))
    page = (select(WebhookDelivery).where(*where)
            .order_by(WebhookDelivery.id.desc()).limit(limit).offset(offset))
    return list(session.scalars(page)), int(total or 0)


def attempts_of(session: Session, delivery_ids: Iterable[int]) -> dict[int, list[WebhookAttempt]]:
    """Delivery id -> its attempts, first attempt first."""
    ids = list(delivery_ids)
    out: dict[int, list[WebhookAttempt]] = {i: [] for i in ids}
    if ids:
        query = (select(WebhookAttempt).where(WebhookAttempt.delivery_id.in_(ids))
                 .order_by(WebhookAttempt.delivery_id, WebhookAttempt.attempt_no))
        for attempt in session.scalars(query):
            out[attempt.delivery_id].append(attempt)
    return out


def _claimable(now: datetime):  # noqa: ANN202 - a SQL condition
    d = WebhookDelivery
    return or_(and_(d.status == "pending", d.next_attempt_at <= now),
               and_(d.status == "sending", d.lease_expires_at < now))


def due_deliveries(session: Session, now: datetime, limit: int = 100) -> list[WebhookDelivery]:
    """Deliveries a worker may claim now (due, or claimed by a worker that died), oldest first."""
    query = (select(WebhookDelivery).where(_claimable(now))
             .order_by(WebhookDelivery.next_attempt_at, WebhookDelivery.id).limit(limit))
    return list(session.scalars(query))


def claim_delivery(session: Session, delivery_id: int, owner: str, lease_s: float,
                   now: datetime) -> WebhookDelivery | None:
    """Take a due delivery for one attempt; None when it is not due or another worker has it.

    In one transaction: the delivery becomes ``sending`` (lease until ``now + lease_s``), its
    attempt counter goes up, an attempt left open by a dead worker is marked
    ``interrupted``, and the new attempt's row is opened.
    """
    d = WebhookDelivery
    statement = (update(d).where(d.id == delivery_id, _claimable(now))
                 .values(status="sending", lease_owner=owner,
                         lease_expires_at=now + timedelta(seconds=lease_s),
                         attempt=d.attempt + 1, last_attempt_at=now)
                 .execution_options(synchronize_session=False))
    if session.execute(statement).rowcount != 1:
        return None
    delivery = session.get(WebhookDelivery, delivery_id)
    session.refresh(delivery)
    session.execute(update(WebhookAttempt)
                    .where(WebhookAttempt.delivery_id == delivery_id,
                           WebhookAttempt.outcome.is_(None))
                    .values(outcome="interrupted", finished_at=now,
                            error="the worker stopped before it recorded a result")
                    .execution_options(synchronize_session=False))
    session.add(WebhookAttempt(delivery_id=delivery_id, attempt_no=delivery.attempt,
                               worker=owner, started_at=now))
    session.flush()
    return delivery


@dataclass(frozen=True)
class AttemptOutcome:
    """What one attempt came to (``retry.decide``'s outcome and the receiver's answer)."""

    outcome: str
    status_code: int | None
    error: str | None
    duration_s: float
    response_excerpt: str
    next_attempt_at: datetime | None
    finished_at: datetime


_STATUS_OF = {"delivered": "delivered", "retry": "pending", "failed": "failed",
              "disabled": "failed"}


def finish_attempt(session: Session, delivery_id: int, attempt_no: int, owner: str,
                   result: AttemptOutcome) -> bool:
    """Record an attempt's outcome; False when the lease was lost (the attempt row is
    recorded anyway, the delivery's state is left to the worker that holds it now)."""
    session.execute(update(WebhookAttempt)
                    .where(WebhookAttempt.delivery_id == delivery_id,
                           WebhookAttempt.attempt_no == attempt_no)
                    .values(outcome=result.outcome, status_code=result.status_code,
                            error=result.error, duration_s=result.duration_s,
                            response_excerpt=result.response_excerpt,
                            finished_at=result.finished_at)
                    .execution_options(synchronize_session=False))
    d = WebhookDelivery
    values: dict[str, Any] = dict(status=_STATUS_OF[result.outcome], status_code=result.status_code,
                                  error=result.error, next_attempt_at=result.next_attempt_at,
                                  lease_owner=None, lease_expires_at=None)
    if result.outcome == "delivered":
        values["delivered_at"] = result.finished_at
    statement = (update(d).where(d.id == delivery_id, d.status == "sending",
                                 d.lease_owner == owner, d.attempt == attempt_no)
                 .values(**values).execution_options(synchronize_session=False))
    return session.execute(statement).rowcount == 1


def redeliver(session: Session, delivery_id: int, now: datetime) -> WebhookDelivery | None:
    """Queue a delivery again now with a new round of the retry schedule (same webhook-id).

    Returns None when it does not exist or is being sent at this moment.
    """
    d = WebhookDelivery
    statement = (update(d).where(d.id == delivery_id, d.status != "sending")
                 .values(status="pending", next_attempt_at=now, schedule_base=d.attempt)
                 .execution_options(synchronize_session=False))
    if session.execute(statement).rowcount != 1:
        return None
    delivery = session.get(WebhookDelivery, delivery_id)
    session.refresh(delivery)
    return delivery


def list_allow_entries(session: Session) -> list[WebhookAllowEntry]:
    """The SSRF allow-list, oldest first."""
    return list(session.scalars(select(WebhookAllowEntry).order_by(WebhookAllowEntry.id)))


def add_allow_entry(session: Session, entry: str, note: str | None = None,
                    created_by: int | None = None) -> WebhookAllowEntry | None:
    """Allow-list a CIDR or host name (as given, lower case); None when it is listed already."""
    statement = insert_ignoring_conflicts(session, WebhookAllowEntry.__table__, ["entry"])
    statement = statement.values(entry=entry.strip().lower(), note=note, created_by=created_by,
                                 created_at=utcnow())
    new_id = session.execute(statement.returning(WebhookAllowEntry.id)).scalar_one_or_none()
    return None if new_id is None else session.get(WebhookAllowEntry, new_id)


def delete_allow_entry(session: Session, entry_id: int) -> bool:
    """Remove an allow-list entry; False when it did not exist."""
    result = session.execute(delete(WebhookAllowEntry).where(WebhookAllowEntry.id == entry_id)
                             .execution_options(synchronize_session=False))
    return result.rowcount == 1
