"""The UKC alarm on the live path: a 1:100 barge model's rows through the sink, the stored
``ukc`` events, the ``alarm`` messages and the webhook deliveries, a restart that resumes
the stored state, and a berth without UKC settings that judges nothing.

The series and its transitions, worked out by hand: tests/criteria/test_ukc_machine.py and
tests/ukc_alarm_support.py.
"""

from __future__ import annotations

import pytest
from alarm_support import CapturingChannel, subscribe
from ukc_alarm_support import EXPECTED, EXPECTED_TICK, N, TICK_T, add_ukc_site, rows, t_of

from vesselmotion.db.models import WebhookDelivery
from vesselmotion.db.repositories import alarms as alarm_repo
from vesselmotion.db.repositories import ukc as ukc_repo
from vesselmotion.db.session import session_factory, session_scope
from vesselmotion.workers.alarms import AlarmOptions, LiveAlarms
from vesselmotion.workers.streams import _Sink

PUBLIC = "https://vm.example.org"


@pytest.fixture
def sessions(engine):  # noqa: ANN001, ANN201
    return session_factory(engine)


def _feed(sink: _Sink, first: int, end: int, batch: int = 40) -> None:
    for start in range(first, end, batch):
        sink.write(rows(start, min(end, start + batch)))


def _stored(sessions) -> list[tuple]:  # noqa: ANN001
    with session_scope(sessions) as s:
        found, _ = alarm_repo.list_events(s, alarm_repo.EventQuery(origin="live", limit=1000))
        return [(e.t_s, e.from_state, e.to_state, e.value, e.threshold, e.dof, e.statistic,
                 e.criterion, e.window_s, e.berth_id) for e in reversed(found)]


def _same(got: list[tuple], want: list[tuple], berth_id: int) -> None:
    assert len(got) == len(want), f"{got}\n!=\n{want}"
    for g, (t, f, to, v, th) in zip(got, want):
        assert g[0] == pytest.approx(t, abs=1e-6) and g[1:3] == (f, to), (g, t)
        for a, b in ((g[3], v), (g[4], th)):  # prototype m (None for no_data)
            assert (a is None and b is None) or a == pytest.approx(b, rel=1e-9), (g, t)
        assert g[5:] == ("ukc", "minimum", 1.0, 60.0, berth_id), g


def _timed(items) -> list[tuple]:  # noqa: ANN001
    return [(t_of(i), f, t, v, th) for i, f, t, v, th in items]


def test_a_barge_heeling_past_the_threshold_stores_publishes_and_sends_the_ukc_transitions(
        sessions) -> None:  # noqa: ANN001
    site = add_ukc_site(sessions)
    on_berth, _ = subscribe(sessions, "https://a.example/hook", site.berth,
                            ("motion.alarm", "motion.warning"))
    everywhere, _ = subscribe(sessions, "https://b.example/hook")
    subscribe(sessions, "https://c.example/hook", site.plain_berth)
    channel, dispatched = CapturingChannel(), []
    alarms = LiveAlarms(sessions, channel, AlarmOptions(PUBLIC, dispatched.extend))
    _feed(_Sink(sessions, channel, site.stream, site.berth, alarms), 0, N)
    _feed(_Sink(sessions, channel, site.plain_stream, site.plain_berth, alarms), 0, N)
    assert alarms.states(site.berth) == {"ukc": "normal"}
    assert alarms.states(site.plain_berth) == {}  # no UKC settings, no criteria: nothing judged
    assert alarms.tick(TICK_T - 0.5 + 5.0) == []  # 55 prototype s without a sample
    assert len(alarms.tick(TICK_T + 5.0)) == 1  # 60 s: no_data

    want = [*_timed(EXPECTED), EXPECTED_TICK]
    _same(_stored(sessions), want, site.berth)
    messages = [m for _, m in channel.published if m["type"] == "alarm"]
    assert [(m["dof"], m["unit"], m["from_state"], m["to_state"]) for m in messages] == [
        ("ukc", "m", f, t) for _, f, t, _, _ in want]
    assert {m["berth_id"] for m in messages} == {site.berth}

    with session_scope(sessions) as s:
        deliveries = list(s.query(WebhookDelivery))
        by_sub = {sub: sorted(d.payload["data"]["state"] for d in deliveries
                              if d.subscription_id == sub) for sub in (on_berth, everywhere)}
        assert by_sub[on_berth] == ["alarm", "warning", "warning"]
        assert len(by_sub[everywhere]) == len(want) and len(deliveries) == len(want) + 3
        assert sorted(dispatched) == sorted(d.id for d in deliveries)
        alarm = next(d for d in deliveries if d.subscription_id == on_berth
                     and d.event_type == "motion.alarm")
        data = alarm.payload["data"]
        assert (data["dof"], data["statistic"], data["unit"], data["state"],
                data["previous_state"]) == ("ukc", "minimum", "m", "alarm", "warning")
        # The -6 deg heel: 2.0 - (10 sin 6 - 5 (1 - cos 6)) = 0.9821 prototype m, below 1.0.
        assert data["value"] == pytest.approx(0.98211, abs=1e-5)
        assert data["criterion"] == pytest.approx(1.0) and data["threshold"] == pytest.approx(1.0)
        assert data["time"] == "2023-11-14T22:13:43.000Z"  # T0 = 22:13:20 UTC, + 230 / 10 s
        assert data["vessel"] == {"name": "MV Barge"} and data["berth"]["name"] == "Quay U"
        assert alarm.alarm_event_id is not None


def test_a_restarted_process_resumes_the_stored_ukc_state(sessions) -> None:  # noqa: ANN001
    site = add_ukc_site(sessions)
    channel = CapturingChannel()
    first = LiveAlarms(sessions, channel)
    _feed(_Sink(sessions, channel, site.stream, site.berth, first), 0, 251)
    assert first.states(site.berth) == {"ukc": "alarm"}
    # A new process: the machine starts from the stored "alarm" with an empty window; its
    # first value (i = 298, still heeled 6 deg) keeps it there, then the table goes on.
    second = LiveAlarms(sessions, channel)
    _feed(_Sink(sessions, channel, site.stream, site.berth, second), 251, N)
    assert second.states(site.berth) == {"ukc": "normal"}
    _same(_stored(sessions), _timed(EXPECTED), site.berth)


def test_ukc_settings_stored_while_streaming_reach_the_running_monitor(sessions) -> None:  # noqa: ANN001
    from ukc_alarm_support import UKC_SETTINGS

    site = add_ukc_site(sessions, with_ukc=False)
    alarms = LiveAlarms(sessions, CapturingChannel(), AlarmOptions(refresh_s=0.0))
    alarms.push(site.stream, site.berth, rows(0, 60))
    assert alarms.states(site.berth) == {}
    with session_scope(sessions) as s:
        ukc_repo.put_ukc_settings(s, site.berth, UKC_SETTINGS)
    alarms.tick(t_of(60) + 5.0)
    assert alarms.states(site.berth) == {"ukc": "no_data"}
    alarms.push(site.stream, site.berth, rows(61, 200))
    # The new window starts at 61: 48 samples at i = 108 (heel 3 deg from 100, UKC 1.4835):
    # no_data -> warning at once (no hold leaving no_data, as the motions).
    got = [(e[0], e[1], e[2]) for e in _stored(sessions)]
    assert got == [(pytest.approx(t_of(108)), "no_data", "warning")]


def test_a_recording_is_judged_for_ukc_on_its_own_clock(sessions) -> None:  # noqa: ANN001
    from ukc_alarm_support import T0, UKC_SETTINGS

    from vesselmotion.db.repositories import samples as sample_repo
    from vesselmotion.db.repositories import sources
    from vesselmotion.workers.alarms import evaluate_recording

    site = add_ukc_site(sessions, with_ukc=False)
    subscribe(sessions, "https://b.example/hook")
    with session_scope(sessions) as s:  # a constant tide: the recording's clock starts at 0
        ukc_repo.put_ukc_settings(s, site.berth,
                                  {**UKC_SETTINGS, "tide_m": 0.01, "tide_levels": None})
        stream = sources.get_source(s, site.stream)
        recording = sources.create_source(s, sources.SourceSpec(
            kind="recording", berth_id=site.berth, camera_id=stream.camera_id,
            vessel_id=stream.vessel_id, uri="/videos/barge.mp4", fps=10.0))
        sample_repo.insert_samples(s, recording.id, [(r[0], r[1] - T0, *r[2:]) for r in rows()])
        recording_id = recording.id
    assert evaluate_recording(sessions, recording_id) == len(EXPECTED)
    with session_scope(sessions) as s:
        found, _ = alarm_repo.list_events(s, alarm_repo.EventQuery(origin="recording", limit=100))
        got = [(e.t_s, e.dof, e.to_state) for e in reversed(found)]
        assert s.query(WebhookDelivery).count() == 0
        assert alarm_repo.latest_events(s, site.berth, "live", ["ukc"]) == {}
    assert got == [(pytest.approx(i / 10), "ukc", to) for i, _, to, _, _ in EXPECTED]
