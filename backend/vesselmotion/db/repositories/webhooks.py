"""Webhook subscriptions and deliveries (one row per event and subscription)."""

from __future__ import annotations

from collections.abc import Iterable
from datetime import datetime
from typing import Any

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from ..models import WebhookDelivery, WebhookSubscription
from ._dialect import insert_ignoring_conflicts

__all__ = ["create_subscription", "get_subscription", "subscriptions_for", "set_active",
           "enqueue_delivery", "due_deliveries", "record_attempt"]


def create_subscription(session: Session, url: str, secret: str,
                        event_types: Iterable[str] = (),
                        berth_id: int | None = None) -> WebhookSubscription:
    """Subscribe ``url`` to events (``event_types`` empty = all; ``berth_id`` None = all)."""
    subscription = WebhookSubscription(url=url, secret=secret, event_types=list(event_types),
                                       berth_id=berth_id, active=True)
    session.add(subscription)
    session.flush()
    return subscription


def get_subscription(session: Session, subscription_id: int) -> WebhookSubscription | None:
    """The subscription with this id, or None."""
    return session.get(WebhookSubscription, subscription_id)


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


def set_active(session: Session, subscription_id: int, active: bool) -> WebhookSubscription | None:
    """Enable or disable a subscription (e.g. after a 410 from the receiver)."""
    subscription = session.get(WebhookSubscription, subscription_id)
    if subscription is not None:
        subscription.active = active
        session.flush()
    return subscription


def enqueue_delivery(session: Session, subscription_id: int, event_id: str, event_type: str,
                     payload: dict[str, Any], due_at: datetime) -> bool:
    """Queue an event for a subscription; False when it was queued before (idempotent)."""
    statement = insert_ignoring_conflicts(session, WebhookDelivery.__table__,
                                          ["subscription_id", "event_id"])
    statement = statement.values(
        subscription_id=subscription_id, event_id=event_id, event_type=event_type,
        payload=payload, attempt=0, next_attempt_at=due_at, created_at=due_at)
    # RETURNING yields the new id, or no row when the conflict skipped the insert.
    new_id = session.execute(statement.returning(WebhookDelivery.id)).scalar_one_or_none()
    return new_id is not None


def due_deliveries(session: Session, now: datetime, limit: int = 100) -> list[WebhookDelivery]:
    """Undelivered deliveries whose next attempt is due, oldest first."""
    query = (select(WebhookDelivery)
             .where(WebhookDelivery.delivered_at.is_(None),
                    WebhookDelivery.next_attempt_at <= now)
             .order_by(WebhookDelivery.next_attempt_at, WebhookDelivery.id).limit(limit))
    return list(session.scalars(query))


def record_attempt(session: Session, delivery_id: int, status_code: int | None,
                   error: str | None, next_attempt_at: datetime | None,
                   delivered_at: datetime | None = None) -> WebhookDelivery:
    """Count one attempt and its outcome; ``next_attempt_at`` None = give up."""
    delivery = session.get(WebhookDelivery, delivery_id)
    if delivery is None:
        raise LookupError(f"webhook delivery {delivery_id} does not exist")
    delivery.attempt += 1
    delivery.status_code, delivery.error = status_code, error
    delivery.next_attempt_at, delivery.delivered_at = next_attempt_at, delivered_at
    session.flush()
    return delivery
