"""Webhook deliveries sent to a real HTTP receiver on loopback, which checks every signature
with its own HMAC-SHA256 (tests/alarm_support.py), with a compressed retry schedule; and a
real Celery worker SIGKILLed in the middle of a delivery.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from datetime import timedelta
from pathlib import Path

import httpx
import pytest
from alarm_support import (EXPECTED, Receiver, add_site, allow_loopback, expected_signature,
                           free_port, rows, subscribe, wait_for)

from vesselmotion.alerts import DeliveryOptions, RetryPolicy, WebhookVerificationError, verify
from vesselmotion.alerts.payload import message_id
from vesselmotion.db import migrate
from vesselmotion.db.base import utcnow
from vesselmotion.db.repositories import webhooks as repo
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.live.channel import InProcessChannel
from vesselmotion.settings import load_settings
from vesselmotion.workers.alarms import LiveAlarms
from vesselmotion.workers.celery_app import TASK_MODULES, create_celery
from vesselmotion.workers.webhooks import (DELIVER_TASK, WebhookRuntime, send_delivery,
                                           sweep_once)

FAST = WebhookRuntime(RetryPolicy(first_delay_s=0.2, factor=2.0, max_delay_s=1.0, max_attempts=3),
                      DeliveryOptions(connect_timeout_s=1.0, timeout_s=2.0), lease_s=10.0,
                      poll_s=0.05)


@pytest.fixture
def sessions(engine):  # noqa: ANN001, ANN201
    return session_factory(engine)


@pytest.fixture
def receivers():  # noqa: ANN201
    made: list[Receiver] = []
    yield made
    for r in made:
        r.stop()


def _delivery(sessions, url: str, secret: str | None = None,  # noqa: ANN001
              payload: dict | None = None) -> tuple[int, int, str]:
    sub, secret = subscribe(sessions, url, secret=secret)
    with session_scope(sessions) as s:
        outgoing = repo.OutgoingEvent("evt_x", "motion.alarm",
                                      payload or {"type": "motion.alarm", "data": {"v": 1}})
        delivery = repo.enqueue_delivery(s, sub, outgoing, utcnow())
    return delivery, sub, secret


def _sweep_until_final(sessions, delivery_id: int, on_attempt=None, limit_s: float = 20):  # noqa: ANN001, ANN201
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        sweep_once(sessions, FAST)
        with session_scope(sessions) as s:
            d = repo.get_delivery(s, delivery_id)
            status, attempts = d.status, d.attempt
            log = repo.attempts_of(s, [delivery_id])[delivery_id]
            summary = [(a.attempt_no, a.outcome, a.status_code, a.finished_at, a.error) for a in log]
            next_at = d.next_attempt_at
        if on_attempt is not None:
            on_attempt(attempts)
        if status in ("delivered", "failed"):
            return status, summary, next_at
        time.sleep(0.05)
    raise AssertionError(f"delivery {delivery_id} still {status} after {limit_s} s: {summary}")


def test_transitions_reach_the_receiver_signed_in_order(sessions, receivers) -> None:
    site = add_site(sessions)
    allow_loopback(sessions)
    receiver = Receiver(secret="")
    receivers.append(receiver)
    url = receiver.start()
    _, receiver.secret = subscribe(sessions, url, site.berth)
    alarms = LiveAlarms(sessions, InProcessChannel())
    alarms.push(site.stream, site.berth, rows(0, 300))  # normal, warning, alarm
    while sweep_once(sessions, FAST):
        pass
    got = [(r.verdict, r.payload["type"], r.payload["data"]["previous_state"]) for r in receiver.received]
    assert got == [("ok", f"motion.{to}", frm) for _, frm, to, _, _ in EXPECTED[:3]]
    assert len({r.webhook_id for r in receiver.received}) == 3
    assert all(r.headers["content-type"] == "application/json" for r in receiver.received)
    assert sweep_once(sessions, FAST) == 0  # delivered: nothing is sent again


def test_the_receiver_rejects_tampered_and_stale_messages(sessions, receivers) -> None:
    allow_loopback(sessions)
    receiver = Receiver(secret="")
    receivers.append(receiver)
    url = receiver.start()
    delivery, _, receiver.secret = _delivery(sessions, url)
    assert send_delivery(sessions, delivery, FAST) == "delivered"
    (genuine,) = receiver.received
    assert genuine.verdict == "ok"
    assert verify(receiver.secret, genuine.headers, genuine.body) == genuine.webhook_id

    def replay(headers: dict, body: bytes) -> int:
        keep = {k: v for k, v in headers.items() if k.startswith("webhook-")}
        return httpx.post(url, content=body, headers=keep).status_code

    tampered = genuine.body.replace(b'"v":1', b'"v":2')
    assert tampered != genuine.body
    old = str(int(time.time()) - 600)
    restamped = {**genuine.headers, "webhook-timestamp": old}  # signature not redone
    stale = {**restamped, "webhook-signature": expected_signature(
        receiver.secret, genuine.webhook_id, old, genuine.body)}  # correctly signed, but old
    assert replay(genuine.headers, tampered) == 401
    assert replay(restamped, genuine.body) == 401
    assert replay(stale, genuine.body) == 401
    assert [r.verdict for r in receiver.received[1:]] == ["bad signature", "stale", "stale"]
    for headers, body in ((genuine.headers, tampered), (stale, genuine.body)):
        with pytest.raises(WebhookVerificationError):
            verify(receiver.secret, headers, body)


def test_a_receiver_that_is_down_gets_the_retries_then_the_message(sessions, receivers) -> None:
    allow_loopback(sessions)
    port = free_port()
    receiver = Receiver(secret="")
    receivers.append(receiver)
    delivery, _, receiver.secret = _delivery(sessions, f"http://127.0.0.1:{port}/hook")

    def come_up(attempts: int) -> None:
        if attempts == 2 and not hasattr(receiver, "_server"):
            receiver.start(port)  # after two refused connections

    status, log, _ = _sweep_until_final(sessions, delivery, come_up)
    assert status == "delivered"
    assert [(n, outcome, code) for n, outcome, code, _, _ in log] == [
        (1, "retry", None), (2, "retry", None), (3, "delivered", 200)]
    assert all("ConnectError" in error for *_, error in log[:2])
    (got,) = receiver.received
    assert got.verdict == "ok" and got.webhook_id == message_id(_sub_of(sessions, delivery), "evt_x")


def _sub_of(sessions, delivery_id: int) -> int:  # noqa: ANN001
    with session_scope(sessions) as s:
        return repo.get_delivery(s, delivery_id).subscription_id


def test_retries_keep_the_webhook_id_follow_the_schedule_and_give_up(sessions, receivers) -> None:
    allow_loopback(sessions)
    receiver = Receiver(secret="", answers=[503])
    receivers.append(receiver)
    delivery, _, receiver.secret = _delivery(sessions, receiver.start())
    status, log, next_at = _sweep_until_final(sessions, delivery)
    assert status == "failed" and next_at is None
    assert [(n, outcome, code) for n, outcome, code, _, _ in log] == [
        (1, "retry", 503), (2, "retry", 503), (3, "failed", 503)]
    assert "gave up after 3 attempts" in log[2][4]
    assert [r.verdict for r in receiver.received] == ["ok"] * 3
    assert len({r.webhook_id for r in receiver.received}) == 1  # the same message each time
    assert len({r.body for r in receiver.received}) == 1
    with session_scope(sessions) as s:  # the waits of the schedule, 0.2 s then 0.4 s
        attempts = repo.attempts_of(s, [delivery])[delivery]
        starts = [a.started_at for a in attempts]
        ends = [a.finished_at for a in attempts]
    assert starts[1] - ends[0] >= timedelta(seconds=0.2)
    assert starts[2] - ends[1] >= timedelta(seconds=0.4)
    assert sweep_once(sessions, FAST) == 0 and len(receiver.received) == 3


def test_410_disables_the_subscription(sessions, receivers) -> None:
    allow_loopback(sessions)
    receiver = Receiver(secret="", answers=[410])
    receivers.append(receiver)
    delivery, sub, receiver.secret = _delivery(sessions, receiver.start())
    assert send_delivery(sessions, delivery, FAST) == "disabled"
    with session_scope(sessions) as s:
        subscription = repo.get_subscription(s, sub)
        assert not subscription.active and "410" in subscription.disabled_reason
        assert repo.get_delivery(s, delivery).status == "failed"


def test_loopback_is_refused_unless_allow_listed(sessions, receivers) -> None:
    receiver = Receiver(secret="")
    receivers.append(receiver)
    delivery, _, receiver.secret = _delivery(sessions, receiver.start())
    assert send_delivery(sessions, delivery, FAST) == "failed"  # at once: no retry can help
    assert receiver.received == []
    with session_scope(sessions) as s:
        (attempt,) = repo.attempts_of(s, [delivery])[delivery]
        assert "loopback" in attempt.error and attempt.status_code is None
        repo.redeliver(s, delivery, utcnow())
    allow_loopback(sessions)
    assert send_delivery(sessions, delivery, FAST) == "delivered"
    assert [r.verdict for r in receiver.received] == ["ok"]


def test_two_workers_racing_send_once(sessions, receivers) -> None:
    allow_loopback(sessions)
    receiver = Receiver(secret="", hold=threading.Event())
    receivers.append(receiver)
    delivery, _, receiver.secret = _delivery(sessions, receiver.start())
    first = threading.Thread(target=send_delivery, args=(sessions, delivery, FAST, "w1"))
    first.start()
    wait_for(receiver.arrived.is_set, 10, "the first worker's request")
    assert send_delivery(sessions, delivery, FAST, "w2") is None  # claimed by w1
    receiver.hold.set()
    first.join(10)
    assert len(receiver.received) == 1


# ------------------------------------------------------------- a real worker
def _worker_env(data_dir: Path, db_url: str, broker: str) -> dict[str, str]:
    return {"VM_DATA_DIR": str(data_dir), "VM_DATABASE_URL": db_url, "VM_BROKER_URL": broker,
            "VM_WEBHOOK_TIMEOUT_S": "2", "VM_WEBHOOK_POLL_S": "0.2",
            "VM_WEBHOOK_RETRY_FIRST_S": "0.5"}


@pytest.mark.slow
@pytest.mark.redis
@pytest.mark.postgres
def test_a_worker_killed_mid_delivery_sends_no_duplicate_after_restart(
        clean_env: Path, pg_schema_url: str, redis_test_url: str, start_worker, receivers) -> None:
    assert "vesselmotion.workers.webhooks" in TASK_MODULES
    migrate.upgrade(pg_schema_url)
    engine = make_engine(pg_schema_url)
    sessions = session_factory(engine)
    env = _worker_env(clean_env / "data", pg_schema_url, redis_test_url)
    app = create_celery(load_settings(env_file=None, data_dir=clean_env / "data",
                                      database_url=pg_schema_url, broker_url=redis_test_url))
    try:
        allow_loopback(sessions)
        receiver = Receiver(secret="", hold=threading.Event())
        receivers.append(receiver)
        delivery, sub, receiver.secret = _delivery(sessions, receiver.start())
        first = start_worker(env)
        app.send_task(DELIVER_TASK, args=[delivery])
        wait_for(receiver.arrived.is_set, 60, f"the first request\n{first.log_tail()}")
        os.killpg(first.process.pid, signal.SIGKILL)  # the receiver has it; no answer went back
        first.process.wait(10)
        receiver.hold = None  # from now on the receiver answers at once
        with session_scope(sessions) as s:
            d = repo.get_delivery(s, delivery)
            assert (d.status, d.attempt, d.delivered_at) == ("sending", 1, None)
        second = start_worker(env)
        wait_for(lambda: _status(sessions, delivery) == "delivered", 60,
                 f"the delivery after the claim expired\n{second.log_tail()}")
        # A delivered message is not sent again: neither by the sweep nor by its task.
        task_id = app.send_task(DELIVER_TASK, args=[delivery]).id
        wait_for(lambda: f"{DELIVER_TASK}[{task_id}] succeeded" in second.log_tail(100), 30,
                 f"the task to run\n{second.log_tail()}")
        time.sleep(1.0)  # and five sweeps
        with session_scope(sessions) as s:
            log = repo.attempts_of(s, [delivery])[delivery]
            summary = [(a.attempt_no, a.outcome) for a in log]
    finally:
        engine.dispose()
    assert [r.verdict for r in receiver.received] == ["ok", "ok"]
    ids = {r.webhook_id for r in receiver.received}
    assert ids == {message_id(sub, "evt_x")}  # the resent message is the same message
    assert receiver.received[0].body == receiver.received[1].body
    assert summary == [(1, "interrupted"), (2, "delivered")]


def _status(sessions, delivery_id: int) -> str:  # noqa: ANN001
    with session_scope(sessions) as s:
        return repo.get_delivery(s, delivery_id).status
