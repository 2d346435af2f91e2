"""Webhook subscriptions, their deliveries with every attempt, and the SSRF allow-list.

A delivery is one event for one subscription. Its ``webhook-id`` is not stored: it is
derived from (subscription, event) (``alerts.payload.message_id``), so it is the same on
every attempt, redelivery and restart. A worker **claims** a delivery before sending it
(``status`` = ``sending`` with ``lease_owner`` and ``lease_expires_at``, in the same
transaction as its attempt row), so no two workers send it at once; a claim whose worker
died expires and the delivery is sent again (same ``webhook-id``: receivers deduplicate).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (JSON, Boolean, ForeignKey, Index, String, Text, UniqueConstraint,
                        true)
from sqlalchemy.orm import Mapped, mapped_column

from ..base import Base, BigId, utcnow
from ._checks import one_of

__all__ = ["DELIVERY_STATUSES", "ATTEMPT_OUTCOMES", "WebhookSubscription", "WebhookDelivery",
           "WebhookAttempt", "WebhookAllowEntry"]

DELIVERY_STATUSES = ("pending", "sending", "delivered", "failed")
ATTEMPT_OUTCOMES = ("delivered", "retry", "failed", "disabled", "interrupted")


class WebhookSubscription(Base):
    """An endpoint that receives events (``event_types`` = list of names; [] = all).

    ``berth_id`` None = every berth. ``secret`` signs deliveries (Standard Webhooks).
    ``disabled_reason`` says why it was switched off (by an admin, or a 410 Gone).
    """

    __tablename__ = "webhook_subscriptions"

    id: Mapped[int] = mapped_column(primary_key=True)
    berth_id: Mapped[int | None] = mapped_column(
        ForeignKey("berths.id", ondelete="CASCADE"), index=True)
    url: Mapped[str] = mapped_column(Text)
    secret: Mapped[str] = mapped_column(String(200))
    event_types: Mapped[list[str]] = mapped_column(JSON, default=list)
    description: Mapped[str | None] = mapped_column(Text)
    active: Mapped[bool] = mapped_column(Boolean, default=True, server_default=true())
    disabled_reason: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    def __repr__(self) -> str:
        return f"WebhookSubscription(id={self.id!r}, url={self.url!r}, secret=<hidden>)"


class WebhookDelivery(Base):
    """One event for one subscription; ``attempt`` counts tries, the last outcome is kept.

    ``schedule_base`` is the number of attempts made before the current round of the retry
    schedule (a manual redelivery starts a new round). ``alarm_event_id`` links the alarm
    event it announces (None for a test message).
    """

    __tablename__ = "webhook_deliveries"
    __table_args__ = (
        UniqueConstraint("subscription_id", "event_id"),
        Index("ix_webhook_deliveries_next_attempt_at", "next_attempt_at"),
        one_of("status", DELIVERY_STATUSES),
    )

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    subscription_id: Mapped[int] = mapped_column(
        ForeignKey("webhook_subscriptions.id", ondelete="CASCADE"))
    alarm_event_id: Mapped[int | None] = mapped_column(
        ForeignKey("alarm_events.id", ondelete="SET NULL"), index=True)
    event_id: Mapped[str] = mapped_column(String(64))
    event_type: Mapped[str] = mapped_column(String(64))
    payload: Mapped[dict[str, Any]] = mapped_column(JSON)
    status: Mapped[str] = mapped_column(String(16), default="pending", server_default="pending")
    attempt: Mapped[int] = mapped_column(default=0, server_default="0")
    schedule_base: Mapped[int] = mapped_column(default=0, server_default="0")
    status_code: Mapped[int | None]
    error: Mapped[str | None] = mapped_column(Text)
    next_attempt_at: Mapped[datetime | None]
    last_attempt_at: Mapped[datetime | None]
    lease_owner: Mapped[str | None] = mapped_column(String(200))
    lease_expires_at: Mapped[datetime | None]
    delivered_at: Mapped[datetime | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class WebhookAttempt(Base):
    """One attempt of a delivery: when, by which worker, and what came of it.

    ``outcome`` is NULL while the attempt runs; ``interrupted`` when its worker died
    before it could record the result (the receiver may or may not have the message).
    """

    __tablename__ = "webhook_attempts"
    __table_args__ = (
        UniqueConstraint("delivery_id", "attempt_no"),
        one_of("outcome", ATTEMPT_OUTCOMES),
    )

    id: Mapped[int] = mapped_column(BigId, primary_key=True, autoincrement=True)
    delivery_id: Mapped[int] = mapped_column(
        ForeignKey("webhook_deliveries.id", ondelete="CASCADE"))
    attempt_no: Mapped[int]
    worker: Mapped[str | None] = mapped_column(String(200))
    started_at: Mapped[datetime]
    finished_at: Mapped[datetime | None]
    outcome: Mapped[str | None] = mapped_column(String(16))
    status_code: Mapped[int | None]
    error: Mapped[str | None] = mapped_column(Text)
    duration_s: Mapped[float | None]
    response_excerpt: Mapped[str | None] = mapped_column(Text)


class WebhookAllowEntry(Base):
    """An SSRF exception an admin made: a CIDR (``10.0.0.0/8``, ``::1/128``) or a host name."""

    __tablename__ = "webhook_allowlist"

    id: Mapped[int] = mapped_column(primary_key=True)
    entry: Mapped[str] = mapped_column(String(255), unique=True)
    note: Mapped[str | None] = mapped_column(Text)
    created_by: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
