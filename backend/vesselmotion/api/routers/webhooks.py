"""Webhook subscriptions, their delivery log, redelivery, the test button, the SSRF allow-list.

Admins only (a subscription's URL may carry the receiver's own token):

- ``GET/POST /api/v1/webhooks``, ``GET/PATCH/DELETE /api/v1/webhooks/{id}``; the signing
  secret ``whsec_<base64>`` is in the creation answer only.
- ``GET /api/v1/webhooks/{id}/deliveries`` (``status``, ``limit``, ``offset``): each
  delivery with its attempts (response codes, errors, durations).
- ``POST /api/v1/webhooks/{id}/test``: a ``webhook.test`` message now.
- ``GET /api/v1/webhook-deliveries/{id}``; ``POST .../redeliver``: again now, with a new
  round of the retry schedule and the same ``webhook-id`` (409 while it is being sent).
- ``GET/POST /api/v1/webhook-allowlist``, ``DELETE /api/v1/webhook-allowlist/{id}``: the
  CIDRs and host names webhooks may reach although they are not public.

An alarm event's ``dof`` is a DOF name or ``ukc`` (the berth's under-keel clearance alarm,
``statistic`` ``minimum``, ``unit`` m): the payloads are described in ``PAYLOAD_DOC``.
"""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException, Query, Request, Response

from ...alerts import AllowList, UnsafeURLError, check_url, generate_secret, message_id
from ...db.repositories import berths as berth_repo
from ...db.repositories import webhooks as repo
from ...db.session import session_scope
from ...workers import alarm_store
from ..access import AdminDep, now_utc
from ..alarm_schemas import (AllowEntryIn, AllowEntryOut, DeliveryOut, DeliveryPage, Queued,
                             SubscriptionCreated, SubscriptionIn, SubscriptionOut,
                             SubscriptionPatch, allow_entry_out, delivery_out, subscription_out)
from ..deps import SessionDep
from ..job_schemas import API_PREFIX
from .alarms import dispatch

__all__ = ["router", "PAYLOAD_DOC"]

router = APIRouter(prefix=API_PREFIX, tags=["webhooks"])

PAYLOAD_DOC = """
**Events**: `motion.no_data`, `motion.normal`, `motion.warning`, `motion.alarm` (a berth's
alarm state of one DOF changed, live streams only), `motion.acknowledged` (an operator
acknowledged it), `webhook.test` (the test button). The berth's under-keel clearance
alarm (a berth with UKC settings and a `threshold_m`) sends the same event types with
`dof` `ukc`, `statistic` `minimum` (the least UKC over the berth's `ukc_window_s`) and
`unit` `m` (prototype metres; `criterion` is the threshold).

**Payload** (Standard Webhooks envelope; prototype values in `unit` of `statistic` over the
berth's window; `value`/`threshold` null for no_data; `vessel` null when unknown):

```json
{"type": "motion.alarm", "timestamp": "2026-05-09T07:35:25.000Z",
 "data": {"berth": {"id": 3, "name": "Berth 3"}, "vessel": {"name": "MV Example"},
          "dof": "heave", "statistic": "peak_to_peak", "value": 1.2, "criterion": 1.0,
          "threshold": 1.0, "unit": "m", "state": "alarm", "previous_state": "warning",
          "time": "2026-05-09T07:35:25.000Z",
          "dashboard_url": "https://vm.example.org/#/berths/3"}}
```

`motion.acknowledged` carries `berth`, `vessel`, `dof`, `state`, `acknowledged_by`, `note`,
`time`, `dashboard_url`.

**Signature** ([Standard Webhooks](https://www.standardwebhooks.com/)): headers
`webhook-id` (the same on every retry: deduplicate on it), `webhook-timestamp` (Unix
seconds of the attempt) and `webhook-signature: v1,<base64 HMAC-SHA256>` of
`"{webhook-id}.{webhook-timestamp}.{raw body}"`, keyed with the base64-decoded part of
the secret after `whsec_`. Refuse timestamps more than 5 minutes away.

**Retries**: a 2xx answer is success; 410 Gone disables the subscription; anything else
(or no answer within the timeout) is tried again after 30 s, 90 s, 4.5 min, 13.5 min,
40.5 min, 2.0 h, 6.1 h, 7 h, 7 h (10 attempts over about 23 h), then given up.
Deliveries are at least once: a worker that dies mid-delivery leaves the message to be
sent again with the same `webhook-id`.
"""


def _allow(session: SessionDep) -> AllowList:
    return AllowList.parse(e.entry for e in repo.list_allow_entries(session))


def _checked_url(session: SessionDep, url: str) -> str:
    try:
        return check_url(url, _allow(session)).url
    except UnsafeURLError as err:
        raise HTTPException(422, str(err)) from None
    except OSError:
        return url.strip()  # not resolvable now: checked again at every delivery


def _berth_exists(session: SessionDep, berth_id: int | None) -> None:
    if berth_id is not None and berth_repo.get_berth(session, berth_id) is None:
        raise HTTPException(404, f"berth {berth_id} does not exist")


def _subscription(session: SessionDep, subscription_id: int):  # noqa: ANN202
    found = repo.get_subscription(session, subscription_id)
    if found is None:
        raise HTTPException(404, f"webhook subscription {subscription_id} does not exist")
    return found


@router.get("/webhooks", response_model=list[SubscriptionOut], description=PAYLOAD_DOC)
def list_subscriptions(session: SessionDep, principal: AdminDep,
                       berth_id: int | None = None) -> list[SubscriptionOut]:
    """Webhook subscriptions (without their secrets)."""
    return [subscription_out(s) for s in repo.list_subscriptions(session, berth_id)]


@router.post("/webhooks", status_code=201, response_model=SubscriptionCreated,
             description=PAYLOAD_DOC)
def create_subscription(body: SubscriptionIn, session: SessionDep,
                        principal: AdminDep) -> SubscriptionCreated:
    """Subscribe an http(s) URL; the answer holds the signing secret (shown only now).
    A URL that is not public is refused (422) unless its address is allow-listed."""
    _berth_exists(session, body.berth_id)
    url = _checked_url(session, body.url)
    secret = generate_secret()
    made = repo.create_subscription(session, url, secret, body.event_types, body.berth_id,
                                    body.description)
    return SubscriptionCreated(**subscription_out(made).model_dump(), secret=secret)


@router.get("/webhooks/{subscription_id}", response_model=SubscriptionOut)
def get_subscription(subscription_id: int, session: SessionDep,
                     principal: AdminDep) -> SubscriptionOut:
    """One subscription."""
    return subscription_out(_subscription(session, subscription_id))


@router.patch("/webhooks/{subscription_id}", response_model=SubscriptionOut)
def update_subscription(subscription_id: int, body: SubscriptionPatch, session: SessionDep,
                        principal: AdminDep) -> SubscriptionOut:
    """Change a subscription's URL, berth, event types, description or activity."""
    _subscription(session, subscription_id)
    changes = body.model_dump(exclude_unset=True)
    if "url" in changes:
        changes["url"] = _checked_url(session, changes["url"])
    if changes.get("berth_id") is not None:
        _berth_exists(session, changes["berth_id"])
    if "active" in changes:
        changes["disabled_reason"] = None if changes["active"] else f"disabled by {principal.email}"
    return subscription_out(repo.update_subscription(session, subscription_id, **changes))


@router.delete("/webhooks/{subscription_id}", status_code=204)
def delete_subscription(subscription_id: int, session: SessionDep,
                        principal: AdminDep) -> Response:
    """Remove a subscription and its delivery log."""
    if not repo.delete_subscription(session, subscription_id):
        raise HTTPException(404, f"webhook subscription {subscription_id} does not exist")
    return Response(status_code=204)


@router.get("/webhooks/{subscription_id}/deliveries", response_model=DeliveryPage)
def list_deliveries(subscription_id: int, session: SessionDep, principal: AdminDep,
                    status: Literal["pending", "sending", "delivered", "failed"] | None = None,
                    limit: int = Query(50, ge=1, le=500),
                    offset: int = Query(0, ge=0)) -> DeliveryPage:
    """The subscription's delivery log, newest first, each delivery with its attempts."""
    _subscription(session, subscription_id)
    items, total = repo.list_deliveries(session, subscription_id, status, limit, offset)
    attempts = repo.attempts_of(session, [d.id for d in items])
    return DeliveryPage(items=[delivery_out(d, attempts[d.id]) for d in items], total=total,
                        limit=limit, offset=offset)


@router.post("/webhooks/{subscription_id}/test", status_code=202, response_model=Queued)
def send_test(subscription_id: int, request: Request, principal: AdminDep) -> Queued:
    """Send a ``webhook.test`` message to the subscription now."""
    with session_scope(request.app.state.sessions) as session:
        subscription = _subscription(session, subscription_id)
        delivery_id = alarm_store.test_delivery(session, subscription,
                                                request.app.state.settings.public_url,
                                                now_utc(request))
        queued = Queued(delivery_id=delivery_id, status="pending", webhook_id=message_id(
            subscription.id, repo.get_delivery(session, delivery_id).event_id))
    dispatch(request, [delivery_id])
    return queued


@router.get("/webhook-deliveries/{delivery_id}", response_model=DeliveryOut)
def get_delivery(delivery_id: int, session: SessionDep, principal: AdminDep) -> DeliveryOut:
    """One delivery with its payload and attempts."""
    delivery = repo.get_delivery(session, delivery_id)
    if delivery is None:
        raise HTTPException(404, f"webhook delivery {delivery_id} does not exist")
    return delivery_out(delivery, repo.attempts_of(session, [delivery_id])[delivery_id])


@router.post("/webhook-deliveries/{delivery_id}/redeliver", status_code=202,
             response_model=Queued)
def redeliver(delivery_id: int, request: Request, principal: AdminDep) -> Queued:
    """Send a delivery again now (same ``webhook-id``; a new round of retries)."""
    with session_scope(request.app.state.sessions) as session:
        delivery = repo.get_delivery(session, delivery_id)
        if delivery is None:
            raise HTTPException(404, f"webhook delivery {delivery_id} does not exist")
        if repo.redeliver(session, delivery_id, now_utc(request)) is None:
            raise HTTPException(409, f"webhook delivery {delivery_id} is being sent right now; "
                                "try again when this attempt has ended")
        queued = Queued(delivery_id=delivery_id, status="pending",
                        webhook_id=message_id(delivery.subscription_id, delivery.event_id))
    dispatch(request, [delivery_id])
    return queued


@router.get("/webhook-allowlist", response_model=list[AllowEntryOut])
def list_allowlist(session: SessionDep, principal: AdminDep) -> list[AllowEntryOut]:
    """The SSRF exceptions."""
    return [allow_entry_out(e) for e in repo.list_allow_entries(session)]


@router.post("/webhook-allowlist", status_code=201, response_model=AllowEntryOut)
def add_allowlist(body: AllowEntryIn, session: SessionDep, principal: AdminDep) -> AllowEntryOut:
    """Let webhooks reach a CIDR or host name although it is not public (409 if listed)."""
    try:
        AllowList.parse([body.entry])
    except UnsafeURLError as err:
        raise HTTPException(422, str(err)) from None
    made = repo.add_allow_entry(session, body.entry, body.note, principal.user_id)
    if made is None:
        raise HTTPException(409, f"{body.entry.strip().lower()!r} is allow-listed already")
    return allow_entry_out(made)


@router.delete("/webhook-allowlist/{entry_id}", status_code=204)
def delete_allowlist(entry_id: int, session: SessionDep, principal: AdminDep) -> Response:
    """Remove an SSRF exception (deliveries to it are refused from the next attempt on)."""
    if not repo.delete_allow_entry(session, entry_id):
        raise HTTPException(404, f"allow-list entry {entry_id} does not exist")
    return Response(status_code=204)
