"""Alarm events and webhook deliveries in the database (SQLite and PostgreSQL): queries,
acknowledgements, claims with leases, attempts, redelivery, the allow-list, migration 0004."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone

import pytest
from sqlalchemy import text
from sqlalchemy.exc import IntegrityError

from vesselmotion.db import migrate
from vesselmotion.db.repositories import alarms, berths, sources, users, webhooks
from vesselmotion.db.session import make_engine

T0 = datetime(2024, 5, 1, 12, 0, tzinfo=timezone.utc)


def _event(berth_id: int, dof: str, from_state: str, to_state: str, minutes: float,
           source_id: int | None = None, origin: str = "live") -> alarms.EventSpec:
    at = T0 + timedelta(minutes=minutes)
    value = None if to_state == "no_data" else 0.9
    return alarms.EventSpec(berth_id=berth_id, dof=dof, from_state=from_state, to_state=to_state,
                            statistic="peak_to_peak", value=value,
                            threshold=None if value is None else 0.8, criterion=1.0,
                            window_s=600.0, t_s=at.timestamp(), at=at, origin=origin,
                            source_id=source_id)


def test_events_are_filtered_paged_and_the_latest_per_dof_found(session, source_id: int) -> None:
    berth_id = sources.get_source(session, source_id).berth_id
    specs = [_event(berth_id, "heave", "no_data", "normal", 0, source_id),
             _event(berth_id, "heave", "normal", "warning", 5, source_id),
             _event(berth_id, "roll", "no_data", "normal", 6, source_id),
             _event(berth_id, "heave", "warning", "alarm", 7, source_id),
             _event(berth_id, "heave", "alarm", "no_data", 9, source_id),
             _event(berth_id, "heave", "no_data", "alarm", 3, source_id, origin="recording")]
    ids = [alarms.record_event(session, s).id for s in specs]
    page, total = alarms.list_events(session, alarms.EventQuery(berth_id=berth_id, limit=2))
    assert total == 6 and [e.id for e in page] == [ids[4], ids[3]]  # newest first
    page, _ = alarms.list_events(session, alarms.EventQuery(berth_id=berth_id, limit=2, offset=2))
    assert [e.id for e in page] == [ids[2], ids[1]]
    heave_alarms, n = alarms.list_events(session, alarms.EventQuery(dof="heave", state="alarm"))
    assert n == 2 and {e.id for e in heave_alarms} == {ids[3], ids[5]}
    window, n = alarms.list_events(session, alarms.EventQuery(
        origin="live", since=T0 + timedelta(minutes=5), until=T0 + timedelta(minutes=9)))
    assert n == 3 and [e.id for e in window] == [ids[3], ids[2], ids[1]]
    latest = alarms.latest_events(session, berth_id)  # live only: the recording is not state
    assert {d: e.id for d, e in latest.items()} == {"heave": ids[4], "roll": ids[2]}
    no_data = alarms.get_event(session, ids[4])
    assert (no_data.value, no_data.threshold, no_data.criterion) == (None, None, 1.0)


def test_a_source_stores_one_transition_per_dof_and_instant(session, source_id: int) -> None:
    berth_id = sources.get_source(session, source_id).berth_id
    spec = _event(berth_id, "sway", "normal", "warning", 1, source_id, "recording")
    assert alarms.record_event(session, spec) is not None
    assert alarms.record_event(session, spec) is None
    assert alarms.delete_source_events(session, source_id) == 1
    assert alarms.record_event(session, spec) is not None


def test_database_checks_states_and_origins(session, source_id: int) -> None:
    berth_id = sources.get_source(session, source_id).berth_id
    for bad in ({"to_state": "panic"}, {"origin": "rumour"}):
        spec = _event(berth_id, "surge", "normal", "warning", 0)
        with pytest.raises(IntegrityError):
            with session.begin_nested():
                alarms.record_event(session, alarms.EventSpec(**{**spec.__dict__, **bad}))


def test_an_event_is_acknowledged_once(session, source_id: int) -> None:
    berth_id = sources.get_source(session, source_id).berth_id
    event = alarms.record_event(session, _event(berth_id, "heave", "normal", "alarm", 0))
    user = users.create_user(session, "op@example.org", "hash", role="operator")
    assert alarms.acknowledge_event(session, event.id, user.id, user.email, "tug called", T0)
    assert not alarms.acknowledge_event(session, event.id, None, "someone", "again", T0)
    session.expire_all()
    back = alarms.get_event(session, event.id)
    assert (back.acknowledged_by, back.ack_by, back.ack_note, back.ack_at) == (
        user.id, "op@example.org", "tug called", T0)


def _out(payload: dict) -> webhooks.OutgoingEvent:
    return webhooks.OutgoingEvent("evt_1", "motion.alarm", payload)


def _outcome(outcome: str, code: int | None, at: datetime,
             retry_at: datetime | None = None) -> webhooks.AttemptOutcome:
    return webhooks.AttemptOutcome(outcome, code, None if code == 200 else f"HTTP {code}", 0.01,
                                   "ok", retry_at, at)


def test_deliveries_are_claimed_by_one_worker_and_retried_when_due(session) -> None:
    sub = webhooks.create_subscription(session, "https://a.example/hook", "whsec_a")
    first = webhooks.enqueue_delivery(session, sub.id, _out({"v": 1}), T0)
    assert first is not None
    assert webhooks.enqueue_delivery(session, sub.id, _out({"v": 1}), T0) is None
    assert webhooks.due_deliveries(session, T0 - timedelta(seconds=1)) == []
    assert webhooks.claim_delivery(session, first, "w1", 60, T0 - timedelta(seconds=1)) is None
    claimed = webhooks.claim_delivery(session, first, "w1", 60, T0)
    assert (claimed.status, claimed.attempt, claimed.lease_owner) == ("sending", 1, "w1")
    assert webhooks.claim_delivery(session, first, "w2", 60, T0 + timedelta(seconds=59)) is None
    retry_at = T0 + timedelta(seconds=30)
    assert webhooks.finish_attempt(session, first, 1, "w1", _outcome("retry", 503, T0, retry_at))
    assert webhooks.due_deliveries(session, T0 + timedelta(seconds=29)) == []
    assert [d.id for d in webhooks.due_deliveries(session, retry_at)] == [first]
    webhooks.claim_delivery(session, first, "w2", 60, retry_at)
    assert webhooks.finish_attempt(session, first, 2, "w2", _outcome("delivered", 200, retry_at))
    session.expire_all()
    back = webhooks.get_delivery(session, first)
    assert (back.status, back.attempt, back.status_code, back.delivered_at, back.payload) == (
        "delivered", 2, 200, retry_at, {"v": 1})
    assert webhooks.due_deliveries(session, T0 + timedelta(days=1)) == []
    assert webhooks.claim_delivery(session, first, "w3", 60, T0 + timedelta(days=1)) is None
    log = webhooks.attempts_of(session, [first])[first]
    assert [(a.attempt_no, a.worker, a.outcome, a.status_code) for a in log] == [
        (1, "w1", "retry", 503), (2, "w2", "delivered", 200)]


def test_a_dead_workers_claim_expires_and_its_attempt_is_interrupted(session) -> None:
    sub = webhooks.create_subscription(session, "https://a.example/hook", "whsec_a")
    delivery = webhooks.enqueue_delivery(session, sub.id, _out({}), T0)
    webhooks.claim_delivery(session, delivery, "dead", 60, T0)
    later = T0 + timedelta(seconds=61)
    assert [d.id for d in webhooks.due_deliveries(session, later)] == [delivery]
    assert webhooks.claim_delivery(session, delivery, "alive", 60, later).attempt == 2
    # The dead worker comes back too late: its result does not overwrite the new claim.
    assert not webhooks.finish_attempt(session, delivery, 1, "dead", _outcome("delivered", 200, later))
    assert webhooks.finish_attempt(session, delivery, 2, "alive", _outcome("failed", 500, later))
    session.expire_all()
    assert webhooks.get_delivery(session, delivery).status == "failed"
    log = webhooks.attempts_of(session, [delivery])[delivery]
    assert [(a.attempt_no, a.outcome) for a in log] == [(1, "delivered"), (2, "failed")]


def test_an_open_attempt_is_marked_interrupted_by_the_next_claim(session) -> None:
    sub = webhooks.create_subscription(session, "https://a.example/hook", "whsec_a")
    delivery = webhooks.enqueue_delivery(session, sub.id, _out({}), T0)
    webhooks.claim_delivery(session, delivery, "dead", 10, T0)
    webhooks.claim_delivery(session, delivery, "alive", 10, T0 + timedelta(seconds=11))
    first, second = webhooks.attempts_of(session, [delivery])[delivery]
    assert (first.outcome, second.outcome) == ("interrupted", None)


def test_redelivery_starts_a_new_round_unless_being_sent(session) -> None:
    sub = webhooks.create_subscription(session, "https://a.example/hook", "whsec_a")
    delivery = webhooks.enqueue_delivery(session, sub.id, _out({}), T0)
    webhooks.claim_delivery(session, delivery, "w", 60, T0)
    assert webhooks.redeliver(session, delivery, T0) is None  # being sent
    webhooks.finish_attempt(session, delivery, 1, "w", _outcome("failed", 500, T0))
    again = webhooks.redeliver(session, delivery, T0 + timedelta(hours=1))
    assert (again.status, again.schedule_base, again.attempt) == ("pending", 1, 1)
    assert webhooks.claim_delivery(session, delivery, "w", 60, T0 + timedelta(hours=1)).attempt == 2


def test_subscriptions_are_updated_deleted_and_disabled(session) -> None:
    quay = berths.create_berth(session, "Q1")
    sub = webhooks.create_subscription(session, "https://a.example/hook", "whsec_a",
                                       ["motion.alarm"], berth_id=quay.id, description="crane")
    webhooks.enqueue_delivery(session, sub.id, _out({}), T0)
    webhooks.update_subscription(session, sub.id, event_types=["motion.warning"])
    assert webhooks.subscriptions_for(session, quay.id, "motion.alarm") == []
    webhooks.set_active(session, sub.id, False, "HTTP 410 Gone")
    assert webhooks.get_subscription(session, sub.id).disabled_reason == "HTTP 410 Gone"
    assert webhooks.subscriptions_for(session, quay.id, "motion.warning") == []
    with pytest.raises(ValueError, match="unknown subscription field"):
        webhooks.update_subscription(session, sub.id, secret="x")
    assert webhooks.delete_subscription(session, sub.id)
    assert webhooks.list_subscriptions(session) == []
    assert webhooks.due_deliveries(session, T0) == []  # its deliveries went with it


def test_allow_list_entries_are_unique(session) -> None:
    entry = webhooks.add_allow_entry(session, " 127.0.0.1 ", "test receiver")
    assert entry.entry == "127.0.0.1"
    assert webhooks.add_allow_entry(session, "127.0.0.1") is None
    webhooks.add_allow_entry(session, "Hooks.Internal")
    assert [e.entry for e in webhooks.list_allow_entries(session)] == ["127.0.0.1", "hooks.internal"]
    assert webhooks.delete_allow_entry(session, entry.id)
    assert not webhooks.delete_allow_entry(session, entry.id)


def test_migration_0004_keeps_rows_written_before_it(db_url: str) -> None:
    migrate.upgrade(db_url, "0003_auth")
    engine = make_engine(db_url)
    try:
        with engine.begin() as c:
            c.execute(text("INSERT INTO berths (id, name, criteria_overrides, created_at) "
                           "VALUES (1, 'Q', '{}', :at)"), {"at": T0.replace(tzinfo=None)})
            c.execute(text("INSERT INTO alarm_events (berth_id, dof, from_state, to_state, value, "
                           "threshold, at) VALUES (1, 'heave', 'normal', 'alarm', 1.2, 1.0, :at)"),
                      {"at": T0.replace(tzinfo=None)})
            c.execute(text("INSERT INTO webhook_subscriptions (id, url, secret, event_types, "
                           "created_at) VALUES (1, 'https://a.example', 'whsec_a', '[]', :at)"),
                      {"at": T0.replace(tzinfo=None)})
            c.execute(text("INSERT INTO webhook_deliveries (subscription_id, event_id, event_type, "
                           "payload, delivered_at, created_at) VALUES (1, 'e', 't', '{}', :at, :at)"),
                      {"at": T0.replace(tzinfo=None)})
        migrate.upgrade(db_url)
        with engine.connect() as c:
            row = c.execute(text("SELECT origin, statistic, criterion, window_s, t_s "
                                 "FROM alarm_events")).one()
            status = c.execute(text("SELECT status FROM webhook_deliveries")).scalar_one()
    finally:
        engine.dispose()
    assert tuple(row) == ("live", "peak_to_peak", 1.0, 600.0, T0.timestamp())
    assert status == "delivered"
