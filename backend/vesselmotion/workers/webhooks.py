"""Sending webhook deliveries: the Celery task, and the sweep that survives restarts.

- ``vesselmotion.deliver_webhook(delivery_id)``: one attempt of a due delivery, queued by
  whoever created it (the stream process after a transition, the API after an
  acknowledgement, a test message or a redelivery).
- The **sweep**: a thread in each worker's main process looks for deliveries that are due
  (a retry whose time came, a task that was lost) or whose claim expired (the worker
  sending it died) every ``VM_WEBHOOK_POLL_S`` and sends them itself, so that alarms are
  not held up behind long processing jobs in the worker pool, and nothing depends on
  the broker redelivering a task.

Each attempt (:func:`send_delivery`) claims the delivery first (``webhooks`` repository:
one worker wins, under a lease of ``2 * (connect + timeout) + 5`` seconds), sends it with
``alerts.deliver`` (SSRF guard after DNS with the admin allow-list, Standard Webhooks
signature, the same ``webhook-id`` every time) and records the outcome of
``alerts.retry.decide``: delivered, retried at the schedule's next time, failed after the
last attempt (about a day with the default schedule), or failed with the subscription
disabled on 410 Gone.

At-least-once: a worker killed after the receiver got the message but before the result
was recorded leaves an ``interrupted`` attempt, and the message is sent again once the
claim expires -- with the same ``webhook-id``, which is what Standard Webhooks receivers
deduplicate on. A delivery whose result was recorded is never sent again unless an admin
asks for a redelivery.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Sequence
from dataclasses import dataclass

from celery import Celery, shared_task
from celery.signals import worker_ready, worker_shutdown
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from ..alerts import (AllowList, DeliveryOptions, Endpoint, RetryPolicy, WebhookMessage, decide,
                      deliver, encode_body, message_id)
from ..db.base import utcnow
from ..db.repositories import webhooks as repo
from ..db.session import session_scope
from ..settings import Settings, load_settings
from .jobs import sessions_for, worker_owner

__all__ = ["DELIVER_TASK", "WebhookRuntime", "send_delivery", "sweep_once", "deliver_webhook",
           "queue_deliveries"]

log = logging.getLogger(__name__)

DELIVER_TASK = "vesselmotion.deliver_webhook"
_sweeper: dict[str, threading.Event] = {}


@dataclass(frozen=True)
class WebhookRuntime:
    """How deliveries are attempted (from the ``VM_WEBHOOK_*`` settings).

    Attributes
    ----------
    policy : RetryPolicy
        The retry schedule.
    options : DeliveryOptions
        Timeouts (the allow-list is read from the database at each attempt).
    lease_s : float
        How long a claim holds, seconds: longer than any attempt can take.
    poll_s : float
        Sweep interval, seconds.
    """

    policy: RetryPolicy
    options: DeliveryOptions
    lease_s: float
    poll_s: float

    @classmethod
    def from_settings(cls, settings: Settings) -> WebhookRuntime:
        timeout_s = settings.webhook_timeout_s
        connect_s = min(5.0, timeout_s)
        policy = RetryPolicy(first_delay_s=settings.webhook_retry_first_s,
                             max_attempts=settings.webhook_retry_attempts)
        return cls(policy, DeliveryOptions(connect_timeout_s=connect_s, timeout_s=timeout_s),
                   2 * (connect_s + timeout_s) + 5.0, settings.webhook_poll_s)


@dataclass(frozen=True)
class _Claimed:
    delivery_id: int
    subscription_id: int
    attempt_no: int
    round_no: int
    endpoint: Endpoint | None  # None: the subscription is disabled
    message: WebhookMessage
    allow: AllowList


def _claim(session: Session, delivery_id: int, owner: str, lease_s: float) -> _Claimed | None:
    delivery = repo.claim_delivery(session, delivery_id, owner, lease_s, utcnow())
    if delivery is None:
        return None
    sub = repo.get_subscription(session, delivery.subscription_id)
    message = WebhookMessage(message_id(sub.id, delivery.event_id), encode_body(delivery.payload))
    allow = AllowList.parse(e.entry for e in repo.list_allow_entries(session))
    endpoint = Endpoint(sub.url, (sub.secret,)) if sub.active else None
    round_no = delivery.attempt - delivery.schedule_base
    return _Claimed(delivery.id, sub.id, delivery.attempt, round_no, endpoint, message, allow)


def send_delivery(sessions: sessionmaker[Session], delivery_id: int, runtime: WebhookRuntime,
                  owner: str | None = None) -> str | None:
    """Make one attempt of a delivery if it is due and no one else is sending it.

    Returns
    -------
    str or None
        The attempt's outcome (delivered, retry, failed, disabled); None when there was
        nothing to do (not due, already delivered, or claimed by another worker).
    """
    owner = owner or worker_owner()
    with session_scope(sessions) as session:
        claimed = _claim(session, delivery_id, owner, runtime.lease_s)
    if claimed is None:
        return None
    now = utcnow()
    if claimed.endpoint is None:
        outcome = repo.AttemptOutcome("failed", None, "the subscription is disabled", 0.0, "",
                                      None, now)
    else:
        result = deliver(claimed.endpoint, claimed.message,
                         dataclasses.replace(runtime.options, allow=claimed.allow))
        now = utcnow()
        decision = decide(claimed.round_no, result, now, runtime.policy)
        outcome = repo.AttemptOutcome(decision.outcome, result.status_code,
                                      None if result.ok else decision.reason, result.duration_s,
                                      result.response_excerpt, decision.next_attempt_at, now)
    with session_scope(sessions) as session:
        kept = repo.finish_attempt(session, claimed.delivery_id, claimed.attempt_no, owner, outcome)
        if outcome.outcome == "disabled":
            repo.set_active(session, claimed.subscription_id, False, outcome.error)
    log.info("webhook delivery %d attempt %d (%s): %s%s", claimed.delivery_id,
             claimed.attempt_no, claimed.message.msg_id, outcome.outcome,
             "" if kept else " (claim lost meanwhile: another worker owns it now)")
    return outcome.outcome


def sweep_once(sessions: sessionmaker[Session], runtime: WebhookRuntime, limit: int = 50) -> int:
    """Send every delivery that is due or whose claim expired; how many were attempted."""
    with session_scope(sessions) as session:
        due = [d.id for d in repo.due_deliveries(session, utcnow(), limit)]
    return sum(send_delivery(sessions, delivery_id, runtime) is not None for delivery_id in due)


@shared_task(name=DELIVER_TASK, ignore_result=True)
def deliver_webhook(delivery_id: int) -> str | None:
    """One attempt of a webhook delivery (nothing when it is not due or already sent)."""
    settings = load_settings()
    return send_delivery(sessions_for(settings), int(delivery_id),
                         WebhookRuntime.from_settings(settings))


def queue_deliveries(app: Celery, delivery_ids: Sequence[int]) -> None:
    """Queue the task for each delivery (the sweep sends any whose task is lost)."""
    for delivery_id in delivery_ids:
        app.send_task(DELIVER_TASK, args=[int(delivery_id)])


def _sweep_loop(stop: threading.Event) -> None:
    settings: Settings | None = None
    while True:
        wait_s = 5.0
        try:
            settings = settings or load_settings()
            runtime = WebhookRuntime.from_settings(settings)
            wait_s = runtime.poll_s
            if sweep_once(sessions_for(settings), runtime):
                wait_s = 0.0  # more may be due: look again at once
        except (SQLAlchemyError, OSError) as err:
            log.warning("webhook sweep skipped: %s", " ".join(str(err).split())[:300])
        except Exception:  # noqa: BLE001 - the loop must survive anything a pass raises
            log.exception("webhook sweep failed")
        if stop.wait(wait_s):
            return


@worker_ready.connect
def _start_sweeper(sender=None, **_kwargs) -> None:  # noqa: ANN001 - celery's signal API
    if sender is None or "loop" in _sweeper:
        return
    stop = _sweeper["loop"] = threading.Event()
    threading.Thread(target=_sweep_loop, args=(stop,), name="vm-webhooks", daemon=True).start()


@worker_shutdown.connect
def _stop_sweeper(**_kwargs) -> None:
    stop = _sweeper.pop("loop", None)
    if stop is not None:
        stop.set()
