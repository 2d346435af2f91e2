"""The webhook endpoints: subscriptions (secret shown once), the SSRF guard and its
allow-list, the test button, the delivery log and redelivery; admins only."""

from __future__ import annotations

import base64

import pytest
from alarm_support import Receiver, add_site
from auth_support import api_key_headers
from fastapi.testclient import TestClient

from vesselmotion.api.app import create_app
from vesselmotion.settings import load_settings
from vesselmotion.workers.webhooks import WebhookRuntime, sweep_once

API = "/api/v1"


@pytest.fixture
def service(clean_env, migrated_url):  # noqa: ANN001, ANN201
    settings = load_settings(env_file=None, data_dir=clean_env / "data", database_url=migrated_url,
                             anonymous_role="none", public_url="https://vm.example.org")
    app = create_app(settings)
    with TestClient(app) as client:
        yield app, client, add_site(app.state.sessions), api_key_headers(app, "admin")


@pytest.fixture
def receiver():  # noqa: ANN201
    made = Receiver(secret="")
    yield made
    made.stop()


def _send_all(app) -> None:  # noqa: ANN001
    runtime = WebhookRuntime.from_settings(app.state.settings)
    while sweep_once(app.state.sessions, runtime):
        pass


def test_subscriptions_are_created_with_a_secret_shown_once(service) -> None:  # noqa: ANN001
    app, client, site, admin = service
    answer = client.post(f"{API}/webhooks", headers=admin, json={
        "url": "https://hooks.example.org/vm", "berth_id": site.berth,
        "event_types": ["motion.alarm", "motion.warning"], "description": "crane PLC"})
    assert answer.status_code == 201, answer.text
    made = answer.json()
    assert made["secret"].startswith("whsec_")
    assert len(base64.b64decode(made["secret"][len("whsec_"):], validate=True)) == 32
    sub_id = made["id"]
    shown = client.get(f"{API}/webhooks/{sub_id}", headers=admin).json()
    assert "secret" not in shown and made["secret"] not in client.get(
        f"{API}/webhooks", headers=admin).text
    assert shown["event_types"] == ["motion.alarm", "motion.warning"] and shown["active"]
    patched = client.patch(f"{API}/webhooks/{sub_id}", headers=admin,
                           json={"active": False, "event_types": []}).json()
    assert (patched["active"], patched["event_types"]) == (False, [])
    assert patched["disabled_reason"].startswith("disabled by admin-")
    assert client.patch(f"{API}/webhooks/{sub_id}", headers=admin,
                        json={"active": True}).json()["disabled_reason"] is None
    assert client.delete(f"{API}/webhooks/{sub_id}", headers=admin).status_code == 204
    assert client.get(f"{API}/webhooks/{sub_id}", headers=admin).status_code == 404
    assert client.delete(f"{API}/webhooks/{sub_id}", headers=admin).status_code == 404


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)  # validation: no SQL differs
@pytest.mark.parametrize(("url", "words"), [
    ("ftp://hooks.example.org/x", "scheme 'ftp' is refused"),
    ("http://127.0.0.1:9/x", "is loopback"),
    ("http://169.254.169.254/latest/meta-data", "cloud metadata"),
    ("http://10.1.2.3/x", "is private"),
    ("https://user:pw@hooks.example.org/x", "carries credentials"),
])
def test_unsafe_urls_are_refused(service, url: str, words: str) -> None:  # noqa: ANN001
    app, client, _, admin = service
    answer = client.post(f"{API}/webhooks", headers=admin, json={"url": url})
    assert answer.status_code == 422 and words in answer.text, answer.text


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_bad_subscriptions_are_refused(service) -> None:  # noqa: ANN001
    app, client, _, admin = service
    assert client.post(f"{API}/webhooks", headers=admin, json={
        "url": "https://hooks.example.org", "event_types": ["motion.panic"]}).status_code == 422
    assert client.post(f"{API}/webhooks", headers=admin, json={
        "url": "https://hooks.example.org", "berth_id": 999}).status_code == 404


def test_the_allow_list_lets_an_internal_receiver_through(service) -> None:  # noqa: ANN001
    app, client, _, admin = service
    url = "http://127.0.0.1:9/x"
    added = client.post(f"{API}/webhook-allowlist", headers=admin,
                        json={"entry": "127.0.0.1", "note": "test receiver"})
    assert added.status_code == 201 and added.json()["entry"] == "127.0.0.1"
    assert client.post(f"{API}/webhook-allowlist", headers=admin,
                       json={"entry": "127.0.0.1"}).status_code == 409
    assert client.post(f"{API}/webhook-allowlist", headers=admin,
                       json={"entry": "http://x/y"}).status_code == 422
    assert client.post(f"{API}/webhooks", headers=admin, json={"url": url}).status_code == 201
    entries = client.get(f"{API}/webhook-allowlist", headers=admin).json()
    assert [e["entry"] for e in entries] == ["127.0.0.1"]
    assert client.delete(f"{API}/webhook-allowlist/{entries[0]['id']}",
                         headers=admin).status_code == 204
    assert client.post(f"{API}/webhooks", headers=admin, json={"url": url}).status_code == 422
    assert client.delete(f"{API}/webhook-allowlist/{entries[0]['id']}",
                         headers=admin).status_code == 404


def test_test_button_log_and_redelivery(service, receiver) -> None:  # noqa: ANN001
    app, client, site, admin = service
    client.post(f"{API}/webhook-allowlist", headers=admin, json={"entry": "127.0.0.1"})
    made = client.post(f"{API}/webhooks", headers=admin,
                       json={"url": receiver.start(), "berth_id": site.berth}).json()
    receiver.secret = made["secret"]
    queued = client.post(f"{API}/webhooks/{made['id']}/test", headers=admin)
    assert queued.status_code == 202
    delivery_id, webhook_id = queued.json()["delivery_id"], queued.json()["webhook_id"]
    _send_all(app)
    (first,) = receiver.received
    assert (first.verdict, first.webhook_id) == ("ok", webhook_id)
    assert first.payload["type"] == "webhook.test"
    assert first.payload["data"]["berth"] == {"id": site.berth, "name": "Quay 1"}
    log = client.get(f"{API}/webhooks/{made['id']}/deliveries", headers=admin).json()
    assert log["total"] == 1
    (entry,) = log["items"]
    assert (entry["status"], entry["status_code"], entry["webhook_id"]) == ("delivered", 200, webhook_id)
    assert [(a["attempt_no"], a["outcome"], a["status_code"]) for a in entry["attempts"]] == [
        (1, "delivered", 200)]
    again = client.post(f"{API}/webhook-deliveries/{delivery_id}/redeliver", headers=admin)
    assert again.status_code == 202 and again.json()["webhook_id"] == webhook_id
    _send_all(app)
    assert [r.webhook_id for r in receiver.received] == [webhook_id, webhook_id]
    detail = client.get(f"{API}/webhook-deliveries/{delivery_id}", headers=admin).json()
    assert [a["outcome"] for a in detail["attempts"]] == ["delivered", "delivered"]
    assert detail["payload"]["type"] == "webhook.test"
    assert client.get(f"{API}/webhooks/{made['id']}/deliveries", headers=admin,
                      params={"status": "failed"}).json()["total"] == 0
    assert client.post(f"{API}/webhook-deliveries/999/redeliver", headers=admin).status_code == 404


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_webhooks_are_for_admins(service) -> None:  # noqa: ANN001
    app, client, _, _admin = service
    paths = [("get", "/webhooks"), ("post", "/webhooks"), ("get", "/webhook-allowlist"),
             ("get", "/webhooks/1/deliveries"), ("post", "/webhooks/1/test"),
             ("post", "/webhook-deliveries/1/redeliver")]
    for method, path in paths:
        assert getattr(client, method)(f"{API}{path}").status_code == 401
        for role in ("viewer", "operator"):
            answer = getattr(client, method)(f"{API}{path}", headers=api_key_headers(app, role))
            assert answer.status_code == 403, (method, path, role)


@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_the_payload_is_documented_in_the_openapi_description(service) -> None:  # noqa: ANN001
    _, client, _, _ = service
    doc = client.get("/openapi.json").json()["paths"]["/api/v1/webhooks"]["post"]["description"]
    for words in ('"dashboard_url": "https://vm.example.org/#/berths/3"', "webhook-signature",
                  '"statistic": "peak_to_peak"', "40.5 min", "motion.acknowledged"):
        assert words in doc
