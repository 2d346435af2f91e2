"""The alarm endpoints: presets, a berth's criteria, its live state, events, acknowledgements,
re-evaluation of a recording; who may do what."""

from __future__ import annotations

import pytest
from alarm_support import EXPECTED, T0, add_site, rows, subscribe
from auth_support import api_key_headers, login
from fastapi.testclient import TestClient

from vesselmotion.api.app import create_app
from vesselmotion.db.models import WebhookDelivery
from vesselmotion.db.repositories import samples as sample_repo
from vesselmotion.db.repositories import sources
from vesselmotion.db.session import session_scope
from vesselmotion.live.channel import InProcessChannel
from vesselmotion.settings import load_settings
from vesselmotion.workers.alarms import LiveAlarms

API = "/api/v1"


class CapturingChannel(InProcessChannel):
    def __init__(self) -> None:
        super().__init__()
        self.published: list[dict] = []

    def publish(self, berth_id, message, *, keep_t_s=None) -> None:  # noqa: ANN001
        self.published.append(message)
        super().publish(berth_id, message, keep_t_s=keep_t_s)


@pytest.fixture
def service(clean_env, migrated_url):  # noqa: ANN001, ANN201
    settings = load_settings(env_file=None, data_dir=clean_env / "data", database_url=migrated_url,
                             anonymous_role="none", public_url="https://vm.example.org")
    app = create_app(settings)
    app.state.live_channel = CapturingChannel()
    with TestClient(app) as client:
        yield app, client, add_site(app.state.sessions)


def _as(app, role: str) -> dict[str, str]:  # noqa: ANN001
    return api_key_headers(app, role)


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)  # the packaged table
def test_presets_follow_the_pianc_table(service) -> None:  # noqa: ANN001
    app, client, _ = service
    answer = client.get(f"{API}/alarms/presets", headers=_as(app, "viewer"))
    assert answer.status_code == 200
    presets = {p["key"]: p for p in answer.json()}
    assert len(presets) == 18
    container = presets["Container vessels / 100% efficiency"]["criteria"]
    assert container["sway"] == {"limit": 0.6, "statistic": "zero_to_peak", "unit": "m",
                                 "warning_at": None}
    assert container["roll"]["limit"] == 3.0 and container["roll"]["statistic"] == "peak_to_peak"
    pianc_2012 = presets["Container vessels (PIANC 2012) / 95% efficiency"]["criteria"]
    assert {d: (c["limit"], c["statistic"]) for d, c in pianc_2012.items()} == {
        "surge": (0.4, "significant_amplitude"), "sway": (0.4, "significant_amplitude")}


def test_an_admin_sets_a_berths_preset_overrides_and_settings(service) -> None:  # noqa: ANN001
    app, client, site = service
    body = {"preset": "Container vessels / 100% efficiency",
            "overrides": {"heave": 1.0, "yaw": None,
                          "sway": {"limit": 0.4, "statistic": "significant_amplitude"}},
            "settings": {"warning_fraction": 0.7, "window_s": 300}}
    answer = client.put(f"{API}/berths/{site.berth}/criteria", json=body, headers=_as(app, "admin"))
    assert answer.status_code == 200, answer.text
    got = client.get(f"{API}/berths/{site.berth}/criteria", headers=_as(app, "viewer")).json()
    assert got == answer.json()
    assert {d: (c["limit"], c["statistic"]) for d, c in got["criteria"].items()} == {
        "surge": (1.0, "peak_to_peak"), "sway": (0.4, "significant_amplitude"),
        "heave": (1.0, "peak_to_peak"), "roll": (3.0, "peak_to_peak"), "pitch": (1.0, "peak_to_peak")}
    assert got["criteria"]["surge"]["warning_at"] == pytest.approx(0.7)
    assert got["settings"] == {"warning_fraction": 0.7, "hold_s": 30.0, "clear_hold_s": 60.0,
                               "hysteresis": 0.1, "no_data_timeout_s": 60.0, "window_s": 300.0,
                               "min_coverage": 0.8, "ukc_warning_margin_m": 0.5,
                               "ukc_window_s": 60.0}
    assert got["settings_set"] == {"warning_fraction": 0.7, "window_s": 300.0}


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)  # validation: no SQL differs
@pytest.mark.parametrize(("body", "status", "words"), [
    ({"preset": "Tugs / towing"}, 400, "known: Fishing vessels"),
    ({"overrides": {"heave": -1}}, 400, "limit for heave must be a finite number > 0"),
    ({"overrides": {"heave": {"max": 1}}}, 400, "may set 'limit' and 'statistic'"),
    ({"overrides": {"heave": {"limit": 1, "statistic": "rms"}}}, 400, "statistic for heave"),
    ({"overrides": {"wobble": 1}}, 422, ""),
    ({"settings": {"hold_s": -1}}, 422, ""),
    ({"settings": {"hold": 3}}, 422, ""),
])
def test_bad_criteria_are_refused_with_the_reason(service, body, status, words) -> None:  # noqa: ANN001
    app, client, site = service
    answer = client.put(f"{API}/berths/{site.berth}/criteria", json=body, headers=_as(app, "admin"))
    assert answer.status_code == status, answer.text
    assert words in answer.text
    unchanged = client.get(f"{API}/berths/{site.berth}/criteria", headers=_as(app, "admin")).json()
    assert list(unchanged["criteria"]) == ["heave"]


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_roles_read_acknowledge_and_configure(service) -> None:  # noqa: ANN001
    app, client, site = service
    put = f"{API}/berths/{site.berth}/criteria"
    assert client.get(put).status_code == 401
    assert client.get(put, headers=_as(app, "viewer")).status_code == 200
    for role in ("viewer", "operator"):
        assert client.put(put, json={}, headers=_as(app, role)).status_code == 403
    assert client.post(f"{API}/alarms/events/1/ack", json={"note": "x"},
                       headers=_as(app, "viewer")).status_code == 403
    assert client.post(f"{API}/alarms/events/1/ack", json={"note": "x"},
                       headers=_as(app, "operator")).status_code == 404
    assert client.post(f"{API}/alarms/evaluations", json={"source_id": site.stream},
                       headers=_as(app, "operator")).status_code == 403
    assert client.get(f"{API}/berths/999/criteria", headers=_as(app, "viewer")).status_code == 404


def _judge(app, site, end: int) -> None:  # noqa: ANN001
    LiveAlarms(app.state.sessions, InProcessChannel()).push(site.stream, site.berth, rows(0, end))


def test_state_and_events_follow_the_series(service) -> None:  # noqa: ANN001
    app, client, site = service
    viewer = _as(app, "viewer")
    state = client.get(f"{API}/berths/{site.berth}/alarms/state", headers=viewer).json()
    assert state == {"berth_id": site.berth, "worst": "no_data",
                     "dofs": [{"dof": "heave", "state": "no_data", "since": None,
                               "acknowledged": False, "event": None}]}
    _judge(app, site, 300)
    state = client.get(f"{API}/berths/{site.berth}/alarms/state", headers=viewer).json()
    (heave,) = state["dofs"]
    assert (state["worst"], heave["state"], heave["event"]["from_state"]) == ("alarm", "alarm", "warning")
    assert heave["event"]["t_s"] == T0 + 203 and heave["since"].startswith("2023-11-14T22:16:43")
    page = client.get(f"{API}/alarms/events", params={"berth_id": site.berth, "limit": 2},
                      headers=viewer).json()
    assert page["total"] == 3 and [e["to_state"] for e in page["items"]] == ["alarm", "warning"]
    rest = client.get(f"{API}/alarms/events", params={"berth_id": site.berth, "limit": 2,
                                                      "offset": 2}, headers=viewer).json()
    assert [e["to_state"] for e in rest["items"]] == ["normal"]
    warn = client.get(f"{API}/alarms/events", params={"state": "warning", "dof": "heave"},
                      headers=viewer).json()
    assert [e["t_s"] - T0 for e in warn["items"]] == [104.0]
    window = client.get(f"{API}/alarms/events", headers=viewer, params={
        "since": "2023-11-14T22:15:04Z", "until": "2023-11-14T22:16:43"}).json()  # naive = UTC
    assert [e["t_s"] - T0 for e in window["items"]] == [104.0]
    assert client.get(f"{API}/alarms/events", params={"dof": "wobble"},
                      headers=viewer).status_code == 422
    one = client.get(f"{API}/alarms/events/{warn['items'][0]['id']}", headers=viewer).json()
    assert one["unit"] == "m" and one["criterion"] == 1.0 and one["window_s"] == 600.0


def test_an_operator_acknowledges_the_current_state_once(service) -> None:  # noqa: ANN001
    app, client, site = service
    subscribe(app.state.sessions, "https://a.example/hook", site.berth, ("motion.acknowledged",))
    _judge(app, site, 300)
    events = client.get(f"{API}/alarms/events", headers=_as(app, "viewer")).json()["items"]
    alarm, warning, normal = events
    csrf = login(client, "operator")  # a browser: session cookie and CSRF header
    ack = f"{API}/alarms/events/{alarm['id']}/ack"
    assert client.post(ack, json={"note": "lines checked"}).status_code == 403  # no CSRF header
    answer = client.post(ack, json={"note": "lines checked"}, headers=csrf)
    assert answer.status_code == 200, answer.text
    done = answer.json()
    assert done["ack_note"] == "lines checked" and done["ack_by"].startswith("operator-")
    assert done["acknowledged_by"] is not None and done["ack_at"] is not None
    again = client.post(ack, json={"note": "again"}, headers=csrf)
    assert again.status_code == 409 and "already acknowledged by operator-" in again.text
    superseded = client.post(f"{API}/alarms/events/{warning['id']}/ack", json={"note": "x"},
                             headers=csrf)
    assert superseded.status_code == 409 and "no longer the current state" in superseded.text
    assert client.post(f"{API}/alarms/events/{alarm['id']}/ack", json={"note": ""},
                       headers=csrf).status_code == 422
    state = client.get(f"{API}/berths/{site.berth}/alarms/state").json()
    assert state["dofs"][0]["acknowledged"] is True
    messages = [m for m in app.state.live_channel.published if m["type"] == "alarm"]
    assert [(m["kind"], m["event_id"], m["ack_note"]) for m in messages] == [
        ("acknowledged", alarm["id"], "lines checked")]
    with session_scope(app.state.sessions) as s:
        (delivery,) = s.query(WebhookDelivery).all()
        data = delivery.payload["data"]
        assert delivery.event_type == "motion.acknowledged" and delivery.alarm_event_id == alarm["id"]
        assert (data["state"], data["note"], data["acknowledged_by"]) == (
            "alarm", "lines checked", done["ack_by"])
        assert data["dashboard_url"] == f"https://vm.example.org/#/berths/{site.berth}"
    del normal


def test_a_return_to_normal_has_nothing_to_acknowledge(service) -> None:  # noqa: ANN001
    app, client, site = service
    _judge(app, site, 60)  # no_data -> normal
    (normal,) = client.get(f"{API}/alarms/events", headers=_as(app, "viewer")).json()["items"]
    answer = client.post(f"{API}/alarms/events/{normal['id']}/ack", json={"note": "fine"},
                         headers=_as(app, "operator"))
    assert answer.status_code == 409 and "nothing to acknowledge" in answer.text


def test_an_admin_judges_a_recording_again(service) -> None:  # noqa: ANN001
    app, client, site = service
    with session_scope(app.state.sessions) as s:
        source = sources.create_source(s, sources.SourceSpec(
            kind="recording", berth_id=site.berth, camera_id=site.camera, vessel_id=site.vessel,
            uri="/videos/run1.mp4", fps=1.0))
        sample_repo.insert_samples(s, source.id, rows(t0=0.0))
        source_id = source.id
    admin = _as(app, "admin")
    answer = client.post(f"{API}/alarms/evaluations", json={"source_id": source_id}, headers=admin)
    assert answer.json() == {"source_id": source_id, "events": len(EXPECTED)}
    page = client.get(f"{API}/alarms/events", params={"origin": "recording"}, headers=admin).json()
    assert sorted(e["t_s"] for e in page["items"]) == [float(i) for i, *_ in EXPECTED]
    recorded = page["items"][0]
    refused = client.post(f"{API}/alarms/events/{recorded['id']}/ack", json={"note": "x"},
                          headers=admin)
    assert refused.status_code == 409 and "processed recording" in refused.text
    assert client.post(f"{API}/alarms/evaluations", json={"source_id": site.stream},
                       headers=admin).status_code == 409
    assert client.post(f"{API}/alarms/evaluations", json={"source_id": 999},
                       headers=admin).status_code == 404
