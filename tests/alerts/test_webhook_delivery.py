"""Deliveries to a real receiver on 127.0.0.1: signatures checked by the receiver, tampering
and staleness rejected, a receiver that is down gets the message on a retry with the same
``webhook-id``, 410 disables, timeouts, redirects and the SSRF guard.

No test sends traffic anywhere but 127.0.0.1 (names resolve through a fake resolver).
"""

from __future__ import annotations

import json
import socket
import time
from datetime import UTC, datetime, timedelta

import httpx

from vesselmotion.alerts import (AlarmContext, AllowList, DeliveryOptions, Endpoint,
                                 WebhookMessage, alarm_payload, decide, deliver, encode_body,
                                 generate_secret, message_id, signature_headers,
                                 transition_event_id)
from vesselmotion.criteria import Transition

LOOPBACK = DeliveryOptions(allow=AllowList.parse(["127.0.0.1/32"]), connect_timeout_s=2.0,
                           timeout_s=2.0)
NOW = datetime(2026, 5, 9, 7, 35, 25, tzinfo=UTC)
TRANSITION = Transition("7", "heave", "warning", "alarm", 1.2, 1.0, "peak_to_peak",
                        NOW.timestamp(), 1.0)
CONTEXT = AlarmContext(7, "Berth 7", "MV Example", "https://vm.example.org/berths/7")


def _message(subscription_id: int = 3) -> WebhookMessage:
    body = encode_body(alarm_payload(TRANSITION, CONTEXT))
    return WebhookMessage(message_id(subscription_id, transition_event_id(TRANSITION)), body)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_signed_delivery_is_verified_by_the_receiver(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    message = _message()
    result = deliver(Endpoint(receiver.url, (secret,)), message, LOOPBACK)
    assert (result.status_code, result.error, result.kind, result.ok) == (204, None, "response", True)
    [got] = receiver.received
    assert got.problem is None and got.body == message.body
    assert got.headers["webhook-id"] == message.msg_id
    assert abs(int(got.headers["webhook-timestamp"]) - time.time()) < 5
    assert got.headers["content-type"] == "application/json"
    assert json.loads(got.body)["data"]["state"] == "alarm"
    assert decide(1, result, NOW).outcome == "delivered"


def test_receiver_rejects_tampered_and_stale_messages(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    message = _message()
    fresh = int(time.time())

    def post(headers: dict[str, str], body: bytes) -> int:
        return httpx.post(receiver.url, content=body, headers=headers, trust_env=False).status_code

    good = signature_headers([secret], message.msg_id, fresh, message.body)
    tampered = message.body.replace(b'"value":1.2', b'"value":0.2')
    assert tampered != message.body
    assert post(good, tampered) == 401
    assert post({**good, "webhook-id": "msg_other"}, message.body) == 401
    assert post({**good, "webhook-timestamp": str(fresh + 1)}, message.body) == 401
    stale = signature_headers([secret], message.msg_id, fresh - 301, message.body)
    assert post(stale, message.body) == 401
    wrong_key = signature_headers([generate_secret()], message.msg_id, fresh, message.body)
    assert post(wrong_key, message.body) == 401
    assert post(good, message.body) == 204
    assert [r.problem for r in receiver.received] == ["bad signature"] * 3 + ["stale", "bad signature", None]
    # deliver() signs with the attempt's own clock; one 400 s slow is stale.
    result = deliver(Endpoint(receiver.url, (secret,)), message, LOOPBACK, now_s=time.time() - 400)
    assert result.status_code == 401 and decide(1, result, NOW).outcome == "retry"


def test_receiver_down_then_up_gets_the_message_with_the_same_id(start_receiver) -> None:
    secret = generate_secret()
    port = _free_port()
    url = f"http://127.0.0.1:{port}/hooks/vm"
    message = _message()
    first = deliver(Endpoint(url, (secret,)), message, LOOPBACK)
    assert first.status_code is None and first.kind == "network" and first.error
    decision = decide(1, first, NOW)
    assert decision.outcome == "retry" and decision.next_attempt_at == NOW + timedelta(seconds=30)

    receiver = start_receiver(secret, port)
    # A worker that restarted rebuilds the message from the stored event: same id.
    rebuilt = _message()
    assert rebuilt == message
    second = deliver(Endpoint(url, (secret,)), rebuilt, LOOPBACK)
    assert second.ok and decide(2, second, decision.next_attempt_at).outcome == "delivered"
    assert [r.headers["webhook-id"] for r in receiver.received] == [message.msg_id]


def test_failed_status_then_success_keeps_the_id(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    receiver.statuses = [500, 503]
    message = _message()
    outcomes = []
    for attempt in (1, 2, 3):
        result = deliver(Endpoint(receiver.url, (secret,)), message, LOOPBACK)
        outcomes.append((result.status_code, decide(attempt, result, NOW).outcome))
    assert outcomes == [(500, "retry"), (503, "retry"), (204, "delivered")]
    assert {r.headers["webhook-id"] for r in receiver.received} == {message.msg_id}
    assert receiver.received[0].problem is None  # every attempt correctly signed


def test_410_disables_the_endpoint(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    receiver.statuses = [410]
    result = deliver(Endpoint(receiver.url, (secret,)), _message(), LOOPBACK)
    decision = decide(1, result, NOW)
    assert (result.status_code, decision.outcome, decision.next_attempt_at) == (410, "disabled", None)


def test_redirects_are_not_followed(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    receiver.statuses = [302]  # pointing at the metadata service
    result = deliver(Endpoint(receiver.url, (secret,)), _message(), LOOPBACK)
    assert result.status_code == 302 and "302" in result.error
    assert len(receiver.received) == 1 and decide(1, result, NOW).outcome == "retry"


def test_slow_receiver_times_out(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    receiver.delay_s = 1.0
    options = DeliveryOptions(allow=LOOPBACK.allow, connect_timeout_s=1.0, timeout_s=0.2)
    started = time.monotonic()
    result = deliver(Endpoint(receiver.url, (secret,)), _message(), options)
    assert time.monotonic() - started < 0.9
    assert (result.status_code, result.kind) == (None, "timeout")
    assert decide(1, result, NOW).outcome == "retry"


def test_key_rotation_signs_with_old_and_new(start_receiver) -> None:
    old, new = generate_secret(), generate_secret()
    receiver_old, receiver_new = start_receiver(old), start_receiver(new)
    for receiver in (receiver_old, receiver_new):
        assert deliver(Endpoint(receiver.url, (old, new)), _message(), LOOPBACK).ok
    signatures = receiver_new.received[0].headers["webhook-signature"].split(" ")
    assert len(signatures) == 2 and all(s.startswith("v1,") for s in signatures)


def test_loopback_is_refused_without_the_allow_list(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    result = deliver(Endpoint(receiver.url, (secret,)), _message(), DeliveryOptions())
    assert (result.status_code, result.kind) == (None, "refused")
    assert "loopback" in result.error
    assert receiver.received == []
    assert decide(1, result, NOW).outcome == "failed"


def test_connects_to_the_checked_address_and_keeps_the_host_name(start_receiver) -> None:
    secret = generate_secret()
    receiver = start_receiver(secret)
    calls = []

    def resolver(host: str, port: int) -> list[str]:
        calls.append(host)
        return ["127.0.0.1"]

    options = DeliveryOptions(allow=AllowList.parse(["hooks.berth.test"]), resolver=resolver,
                              timeout_s=2.0)
    url = f"http://hooks.berth.test:{receiver.port}/in"
    result = deliver(Endpoint(url, (secret,)), _message(), options)
    assert result.ok and calls == ["hooks.berth.test"]  # resolved once, by the guard
    assert receiver.received[0].headers["host"] == f"hooks.berth.test:{receiver.port}"


def test_unresolvable_host_is_a_network_failure_to_retry() -> None:
    def resolver(host: str, port: int) -> list[str]:
        raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")

    options = DeliveryOptions(resolver=resolver)
    result = deliver(Endpoint("https://hooks.example.invalid/x", (generate_secret(),)),
                     _message(), options)
    assert result.kind == "network" and "resolve" in result.error
    assert decide(1, result, NOW).outcome == "retry"
