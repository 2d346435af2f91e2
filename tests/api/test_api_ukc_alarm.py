"""``GET /api/v1/berths/{id}/ukc`` with the live UKC alarm: its state, since when, the levels,
and the event to acknowledge; the UKC events through the alarm event endpoints.

The 1:100 barge model of tests/ukc_alarm_support.py, its rows through the live sink up to
sample 250: the hand-worked table has it in ``alarm`` since sample 230 (T0 + 23 s).
"""

from __future__ import annotations

import pytest
from auth_support import api_key_headers, fast_argon2, make_auth_app  # noqa: F401
from ukc_alarm_support import UKC, UKC_SETTINGS, add_ukc_site, rows, t_of

from vesselmotion.live.channel import InProcessChannel
from vesselmotion.workers.alarms import LiveAlarms
from vesselmotion.workers.streams import _Sink


def test_the_ukc_answer_shows_the_live_alarm_state(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer, operator = api_key_headers(app, "viewer"), api_key_headers(app, "operator")
    site = add_ukc_site(app.state.sessions, with_ukc=False)
    url = f"/api/v1/berths/{site.berth}/ukc"
    stored = client.put(url + "/settings", headers=operator, json=UKC_SETTINGS)
    assert stored.status_code == 200, stored.text

    channel = InProcessChannel()
    sink = _Sink(app.state.sessions, channel, site.stream, site.berth,
                 LiveAlarms(app.state.sessions, channel))
    for start in range(0, 251, 50):
        sink.write(rows(start, min(251, start + 50)))

    answer = client.get(url, headers=viewer, params={"window_s": 5})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    # The fields the dashboard's panel reads are still there (model scale: 0.9821 m / 100).
    assert body["configured"] is True and body["threshold_m"] == 0.01
    assert body["latest"]["ukc_m"] == pytest.approx(UKC[-6.0] / 100, rel=1e-9)
    assert body["latest"]["below_threshold"] is True and body["latest"]["corner"].endswith("port")
    alarm = body["alarm"]
    assert (alarm["judged"], alarm["state"], alarm["acknowledged"]) == (True, "alarm", False)
    assert alarm["since"] == "2023-11-14T22:13:43+00:00"  # T0 = 22:13:20 UTC, + 230 / 10 s
    assert alarm["since_t_s"] == pytest.approx(t_of(230))
    # Levels at the motions' scale: the threshold, and + 0.5 prototype m / 100.
    assert alarm["scale"] == 100.0 and alarm["alarm_below_m"] == 0.01
    assert alarm["warning_below_m"] == pytest.approx(0.015)
    assert alarm["value_prototype_m"] == pytest.approx(UKC[-6.0], rel=1e-9)
    assert alarm["threshold_prototype_m"] == pytest.approx(1.0)

    # The event is an alarm event like the motions': listed, and acknowledged the same way.
    events = client.get("/api/v1/alarms/events", headers=viewer,
                        params={"berth_id": site.berth, "dof": "ukc"}).json()
    assert [(e["to_state"], e["unit"], e["statistic"]) for e in reversed(events["items"])] == [
        ("normal", "m", "minimum"), ("warning", "m", "minimum"), ("alarm", "m", "minimum")]
    assert events["items"][0]["id"] == alarm["event_id"]
    ack = client.post(f"/api/v1/alarms/events/{alarm['event_id']}/ack", headers=operator,
                      json={"note": "pilot told to ease the heel"})
    assert ack.status_code == 200, ack.text
    assert client.get(url, headers=viewer).json()["alarm"]["acknowledged"] is True


def test_without_a_threshold_there_is_no_ukc_alarm(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer, operator = api_key_headers(app, "viewer"), api_key_headers(app, "operator")
    site = add_ukc_site(app.state.sessions, with_ukc=False)
    url = f"/api/v1/berths/{site.berth}/ukc"
    assert client.put(url + "/settings", headers=operator,
                      json={**UKC_SETTINGS, "threshold_m": None}).status_code == 200
    channel = InProcessChannel()
    alarms = LiveAlarms(app.state.sessions, channel)
    _Sink(app.state.sessions, channel, site.stream, site.berth, alarms).write(rows(0, 60))
    assert alarms.states(site.berth) == {}  # nothing judged, nothing stored
    alarm = client.get(url, headers=viewer).json()["alarm"]
    assert (alarm["judged"], alarm["state"]) == (False, None) and "no threshold_m" in alarm["detail"]
    refused = client.put(url + "/settings", headers=operator, json={**UKC_SETTINGS, "threshold_m": 0.0})
    assert refused.status_code == 422 and "threshold_m" in refused.text
