"""``GET /api/v1/berths/{id}/alarms/state`` with the under-keel clearance alarm: a berth with
UKC settings and a threshold lists ``dof`` ``ukc`` after its DOFs; a berth without lists only
its DOFs, as before.

The 1:100 barge model of tests/ukc_alarm_support.py, its rows through the live sink up to
sample 250: the hand-worked table has the UKC in ``alarm`` since sample 230 (T0 + 23 s), the
least UKC then the -6 deg heel's 0.9821 m (prototype) against the 1.0 m threshold. The heave
criterion added below (600 s window, 80 % coverage = 480 prototype seconds of samples) has
no value yet after 251 samples: it stays ``no_data``.
"""

from __future__ import annotations

import pytest
from auth_support import api_key_headers, fast_argon2, make_auth_app  # noqa: F401
from ukc_alarm_support import ALARM_SETTINGS, UKC, UKC_SETTINGS, add_ukc_site, rows, t_of

from vesselmotion.db.repositories import ukc as ukc_repo
from vesselmotion.db.session import session_scope
from vesselmotion.live.channel import InProcessChannel
from vesselmotion.workers.alarms import LiveAlarms
from vesselmotion.workers.streams import _Sink

API = "/api/v1"
HEAVE_CRITERIA = {"preset": None, "overrides": {"heave": 1.0}, "settings": ALARM_SETTINGS}
NO_DATA_HEAVE = {"dof": "heave", "state": "no_data", "since": None, "acknowledged": False,
                 "event": None}


def _stream(app, site, end: int) -> None:  # noqa: ANN001
    channel = InProcessChannel()
    sink = _Sink(app.state.sessions, channel, site.stream, site.berth,
                 LiveAlarms(app.state.sessions, channel))
    for start in range(0, end, 50):
        sink.write(rows(start, min(end, start + 50)))


def test_the_ukc_alarm_is_listed_with_the_dofs(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer, operator = api_key_headers(app, "viewer"), api_key_headers(app, "operator")
    site = add_ukc_site(app.state.sessions)  # "Quay U": UKC settings, threshold 0.01 m
    put = client.put(f"{API}/berths/{site.berth}/criteria", json=HEAVE_CRITERIA,
                     headers=api_key_headers(app, "admin"))
    assert put.status_code == 200, put.text
    url = f"{API}/berths/{site.berth}/alarms/state"

    before = client.get(url, headers=viewer)
    assert before.status_code == 200, before.text
    assert before.json() == {"berth_id": site.berth, "worst": "no_data", "dofs": [
        NO_DATA_HEAVE, {**NO_DATA_HEAVE, "dof": "ukc"}]}

    _stream(app, site, 251)
    state = client.get(url, headers=viewer).json()
    heave, ukc = state["dofs"]
    assert heave == NO_DATA_HEAVE
    assert (state["worst"], ukc["dof"], ukc["state"], ukc["acknowledged"]) == (
        "alarm", "ukc", "alarm", False)
    assert ukc["since"] == "2023-11-14T22:13:43Z"  # T0 = 22:13:20 UTC, + 230 / 10 s
    event = ukc["event"]
    assert (event["dof"], event["origin"], event["from_state"], event["to_state"]) == (
        "ukc", "live", "warning", "alarm")
    assert (event["unit"], event["statistic"], event["window_s"]) == ("m", "minimum", 60.0)
    assert event["t_s"] == pytest.approx(t_of(230))
    assert event["value"] == pytest.approx(UKC[-6.0], rel=1e-9)  # prototype m
    assert event["threshold"] == pytest.approx(1.0) and event["criterion"] == pytest.approx(1.0)
    # The same event as the UKC endpoint's alarm and the event list's newest UKC event.
    assert client.get(f"{API}/berths/{site.berth}/ukc",
                      headers=viewer).json()["alarm"]["event_id"] == event["id"]
    newest = client.get(f"{API}/alarms/events", headers=viewer,
                        params={"berth_id": site.berth, "dof": "ukc", "limit": 1}).json()
    assert newest["items"] == [event]

    ack = client.post(f"{API}/alarms/events/{event['id']}/ack", headers=operator,
                      json={"note": "pilot told to ease the heel"})
    assert ack.status_code == 200, ack.text
    acked = client.get(url, headers=viewer).json()["dofs"][1]
    assert acked["acknowledged"] is True
    assert acked["event"]["ack_note"] == "pilot told to ease the heel"

    # Threshold removed: the UKC is no longer judged, its stored events are not listed.
    cleared = client.put(f"{API}/berths/{site.berth}/ukc/settings", headers=operator,
                         json={**UKC_SETTINGS, "threshold_m": None})
    assert cleared.status_code == 200, cleared.text
    assert client.get(url, headers=viewer).json() == {"berth_id": site.berth, "worst": "no_data",
                                                      "dofs": [NO_DATA_HEAVE]}


def test_berths_without_a_ukc_threshold_list_only_dofs(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer, admin = api_key_headers(app, "viewer"), api_key_headers(app, "admin")
    site = add_ukc_site(app.state.sessions)  # "Quay P": no UKC settings at all
    # "Quay P" without UKC settings, then with UKC settings but no threshold.
    url = f"{API}/berths/{site.plain_berth}/alarms/state"
    assert client.get(url, headers=viewer).json() == {"berth_id": site.plain_berth,
                                                      "worst": None, "dofs": []}
    assert client.put(f"{API}/berths/{site.plain_berth}/criteria", json=HEAVE_CRITERIA,
                      headers=admin).status_code == 200
    expected = {"berth_id": site.plain_berth, "worst": "no_data", "dofs": [NO_DATA_HEAVE]}
    assert client.get(url, headers=viewer).json() == expected
    with session_scope(app.state.sessions) as s:
        ukc_repo.put_ukc_settings(s, site.plain_berth, {**UKC_SETTINGS, "threshold_m": None})
    assert client.get(url, headers=viewer).json() == expected


def test_roles_read_the_state_with_ukc(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    site = add_ukc_site(app.state.sessions)
    url = f"{API}/berths/{site.berth}/alarms/state"
    assert client.get(url).status_code == 401  # anonymous refused
    for role in ("viewer", "operator", "admin"):
        answer = client.get(url, headers=api_key_headers(app, role))
        assert answer.status_code == 200, (role, answer.text)
        assert [d["dof"] for d in answer.json()["dofs"]] == ["ukc"]
    missing = client.get(f"{API}/berths/999999/alarms/state",
                         headers=api_key_headers(app, "viewer"))
    assert missing.status_code == 404 and "berth 999999 does not exist" in missing.text
