"""Alarms on the stored samples: a live stream's rows through the sink, a restart that
resumes the stored state, a recording judged on its own clock, a job's end judging it.

The series and its transitions, worked out by hand, are in tests/alarm_support.py.
"""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor
from datetime import timedelta

import pytest
from alarm_support import CapturingChannel, EXPECTED, EXPECTED_TICK, T0, TICK_INDEX, add_site, rows, subscribe

from vesselmotion.db.models import WebhookDelivery
from vesselmotion.db.repositories import alarms as alarm_repo
from vesselmotion.db.repositories import jobs as job_repo
from vesselmotion.db.repositories import samples as sample_repo
from vesselmotion.db.repositories import sources, webhooks
from vesselmotion.db.session import session_factory, session_scope
from vesselmotion.formats.camera import camera_to_dict
from vesselmotion.formats.vessel import vessel_to_dict
from vesselmotion.live.channel import InProcessChannel
from vesselmotion.live.feed import live_feed
from vesselmotion.synth.presets import default_scene, study_camera
from vesselmotion.workers.alarms import AlarmOptions, LiveAlarms, evaluate_recording
from vesselmotion.workers.job_runner import run_job
from vesselmotion.workers.streams import _Sink

PUBLIC = "https://vm.example.org"


@pytest.fixture
def sessions(engine):  # noqa: ANN001, ANN201
    return session_factory(engine)


def _events(sessions, origin: str = "live") -> list[tuple]:  # noqa: ANN001
    with session_scope(sessions) as s:
        found, _ = alarm_repo.list_events(s, alarm_repo.EventQuery(origin=origin, limit=1000))
        return [(e.t_s, e.from_state, e.to_state, e.value, e.threshold, e.criterion, e.statistic,
                 e.window_s, e.source_id) for e in reversed(found)]


def _expected(items, t0: float, source_id: int) -> list[tuple]:  # noqa: ANN001
    return [(t0 + i, f, t, v, th, 1.0, "peak_to_peak", 600.0, source_id) for i, f, t, v, th in items]


def _same(got: list[tuple], want: list[tuple]) -> None:
    assert len(got) == len(want), f"{got}\n!=\n{want}"
    for g, w in zip(got, want):
        assert g[1:3] == w[1:3] and g[5:] == w[5:], (g, w)
        assert g[0] == pytest.approx(w[0], abs=1e-6)
        for a, b in ((g[3], w[3]), (g[4], w[4])):  # value, threshold (None for no_data)
            assert (a is None and b is None) or a == pytest.approx(b, rel=1e-9), (g, w)


def _feed(sink: _Sink, first: int, end: int, batch: int = 25) -> None:
    for start in range(first, end, batch):
        sink.write(rows(start, min(end, start + batch)))


def test_a_stream_crossing_thresholds_stores_and_sends_exactly_the_transitions(sessions) -> None:
    site = add_site(sessions)
    on_berth, _ = subscribe(sessions, "https://a.example/hook", site.berth,
                            ("motion.alarm", "motion.warning"))
    everywhere, _ = subscribe(sessions, "https://b.example/hook")
    subscribe(sessions, "https://c.example/hook", site.other_berth)
    off, _ = subscribe(sessions, "https://d.example/hook", site.berth)
    with session_scope(sessions) as s:
        webhooks.set_active(s, off, False, "switched off")
    channel, dispatched = CapturingChannel(), []
    alarms = LiveAlarms(sessions, channel, AlarmOptions(PUBLIC, dispatched.extend))
    _feed(_Sink(sessions, channel, site.stream, site.berth, alarms), 0, 600)
    assert alarms.tick(T0 + 599 + 5 + 3) == []  # t = 602: 3 s without measurement
    assert len(alarms.tick(T0 + TICK_INDEX + 5)) == 1  # t = 605: no_data

    with session_scope(sessions) as s:
        assert sample_repo.count_samples(s, site.stream) == 600  # the sink still stores rows
    _same(_events(sessions), _expected([*EXPECTED, EXPECTED_TICK], T0, site.stream))
    messages = [m for b, m in channel.published if m["type"] == "alarm"]
    assert [(m["from_state"], m["to_state"]) for m in messages] == [
        (f, t) for _, f, t, _, _ in [*EXPECTED, EXPECTED_TICK]]
    assert {m["berth_id"] for m in messages} == {site.berth}

    with session_scope(sessions) as s:
        deliveries = {d.id: d for d in s.query(WebhookDelivery)}
        by_sub = {sub: sorted(d.payload["data"]["state"] for d in deliveries.values()
                              if d.subscription_id == sub) for sub in (on_berth, everywhere)}
        assert by_sub[on_berth] == ["alarm", "warning", "warning"]
        assert len(by_sub[everywhere]) == 8 and len(deliveries) == 11
        assert sorted(dispatched) == sorted(deliveries)
        alarm = next(d for d in deliveries.values() if d.subscription_id == on_berth
                     and d.event_type == "motion.alarm")
        data = alarm.payload["data"]
        assert alarm.payload["type"] == "motion.alarm" and data["previous_state"] == "warning"
        assert (data["berth"], data["vessel"], data["dof"], data["statistic"], data["unit"]) == (
            {"id": site.berth, "name": "Quay 1"}, {"name": "MV Model"}, "heave", "peak_to_peak", "m")
        assert data["value"] == pytest.approx(1.2) and data["criterion"] == 1.0
        assert data["time"] == "2023-11-14T22:16:43.000Z"  # T0 = 22:13:20 UTC, + 203 s
        assert data["dashboard_url"] == f"{PUBLIC}/#/berths/{site.berth}"
        assert alarm.alarm_event_id is not None and alarm.status == "pending"


def test_a_restarted_process_resumes_the_stored_state(sessions) -> None:
    site = add_site(sessions)
    channel = CapturingChannel()
    first = LiveAlarms(sessions, channel)
    _feed(_Sink(sessions, channel, site.stream, site.berth, first), 0, 251)
    assert first.states(site.berth) == {"heave": "alarm"}
    # A new process: its monitor starts from the stored "alarm", with an empty window.
    second = LiveAlarms(sessions, channel)
    _feed(_Sink(sessions, channel, site.stream, site.berth, second), 251, 600)
    assert second.states(site.berth) == {"heave": "normal"}
    _same(_events(sessions), _expected(EXPECTED, T0, site.stream))


def test_transitions_reach_the_berths_live_feed(sessions) -> None:
    site = add_site(sessions)
    channel = InProcessChannel()
    alarms = LiveAlarms(sessions, channel)

    async def watch() -> list[dict]:
        feed = live_feed(channel, site.berth, poll_s=0.1)
        got = [await feed.__anext__()]  # subscribed: the (empty) window's end
        await asyncio.to_thread(alarms.push, site.stream, site.berth, rows(0, 60))
        got.append(await asyncio.wait_for(feed.__anext__(), 10))
        await feed.aclose()
        return got

    # A loop of its own in a thread of its own: the test's thread may hold one already.
    with ThreadPoolExecutor(1) as pool:
        window_end, alarm = pool.submit(asyncio.run, watch()).result(30)
    assert window_end == {"type": "window_end", "n": 0}
    assert (alarm["type"], alarm["kind"], alarm["dof"], alarm["to_state"], alarm["unit"]) == (
        "alarm", "transition", "heave", "normal", "m")
    assert alarm["t"] == T0 + 47 and alarm["value"] == pytest.approx(0.5)


def test_rows_older_than_the_monitor_are_not_judged(sessions) -> None:
    site = add_site(sessions)
    alarms = LiveAlarms(sessions, CapturingChannel())
    alarms.push(site.stream, site.berth, rows(0, 60))
    alarms.push(site.stream, site.berth, rows(30, 61))  # re-sent rows: only 60 is new
    assert alarms.rows_skipped == 30
    assert [e[2] for e in _events(sessions)] == ["normal"]


def test_a_criteria_change_reaches_the_running_monitor(sessions) -> None:
    from vesselmotion.workers import alarm_store

    site = add_site(sessions)
    alarms = LiveAlarms(sessions, CapturingChannel(), AlarmOptions(refresh_s=0.0))
    alarms.push(site.stream, site.berth, rows(0, 60))
    with session_scope(sessions) as s:  # heave now alarms at 0.4 m, and roll is judged too
        alarm_store.save_criteria(s, site.berth, None, {"heave": 0.4, "roll": 2.0}, {})
    alarms.tick(T0 + 60 + 5)
    assert alarms.states(site.berth) == {"heave": "normal", "roll": "no_data"}
    alarms.push(site.stream, site.berth, rows(61, 200))
    # The rebuilt window is empty: values resume at its 48th sample, i = 61 + 47 = 108,
    # where samples 100-108 make heave 0.9 m: over 0.4 m, held 3 s (30 s prototype, the
    # default hold) -> alarm at 111 (normal -> alarm at once: both levels held). Roll's
    # 0.0 deg takes it from no_data straight to normal at 108.
    with session_scope(sessions) as s:
        found, _ = alarm_repo.list_events(s, alarm_repo.EventQuery(limit=10))
        got = [(e.t_s - T0, e.dof, e.from_state, e.to_state, e.criterion) for e in reversed(found)]
    assert got == [(47.0, "heave", "no_data", "normal", 1.0), (108.0, "roll", "no_data", "normal", 2.0),
                   (111.0, "heave", "normal", "alarm", 0.4)]


def _recording(sessions, site, with_job: bool = False):  # noqa: ANN001, ANN202
    spec = sources.SourceSpec(kind="recording", berth_id=site.berth, camera_id=site.camera,
                              vessel_id=site.vessel, uri="/videos/run1.mp4", fps=1.0)
    with session_scope(sessions) as s:
        if not with_job:
            source = sources.create_source(s, spec)
            sample_repo.insert_samples(s, source.id, rows(t0=0.0))
            return source.id, source.created_at, None
        config = {"video_path": "/videos/run1.mp4", "fps": 1.0,
                  "camera": camera_to_dict(study_camera()),
                  "vessel": vessel_to_dict(default_scene().vessel)}
        source, job = sources.create_recording(s, spec, config, 600, [(0, 600)])
        sample_repo.insert_samples(s, source.id, rows(t0=0.0))
        return source.id, source.created_at, job.id


def test_a_recording_is_judged_on_its_own_clock_and_sends_nothing(sessions) -> None:
    site = add_site(sessions)
    subscribe(sessions, "https://b.example/hook")
    source_id, uploaded, _ = _recording(sessions, site)
    assert evaluate_recording(sessions, source_id) == len(EXPECTED)
    assert evaluate_recording(sessions, source_id) == len(EXPECTED)  # replaced, not doubled
    _same(_events(sessions, "recording"), _expected(EXPECTED, 0.0, source_id))
    with session_scope(sessions) as s:
        assert s.query(WebhookDelivery).count() == 0
        stored, _ = alarm_repo.list_events(s, alarm_repo.EventQuery(source_id=source_id))
        assert sorted(e.at for e in stored)[0] == uploaded + timedelta(seconds=47)
        assert alarm_repo.latest_events(s, site.berth) == {}  # not the berth's live state


def test_the_worker_that_completes_a_job_judges_its_recording(sessions) -> None:
    site = add_site(sessions)
    source_id, _, job_id = _recording(sessions, site, with_job=True)
    with session_scope(sessions) as s:  # the range was measured (its samples are stored)
        job_repo.begin_job(s, job_id)
        claimed = job_repo.claim_range(s, job_id, "w0", 30)
        job_repo.finish_range(s, claimed.id, "w0")
    assert run_job(sessions, job_id, "w1").status == "done"
    assert len(_events(sessions, "recording")) == len(EXPECTED)
