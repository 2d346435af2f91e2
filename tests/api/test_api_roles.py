"""Who may call the recordings, jobs, streams and live endpoints: each endpoint for each
role, allowed and refused.

Viewers read; operators (and admins) also upload recordings, start and stop streams,
cancel and retry jobs. The endpoints are called on ids that do not exist (or with a body
that cannot be accepted), so "allowed" shows as the handler's own 404/415/200, past the
guard, and "refused" as 401 (no or anonymous credentials) or 403 (too low a role). The
roles do not depend on the database: SQLite only.
"""

from __future__ import annotations

import re

import pytest
from auth_support import api_key_headers, fast_argon2, login, make_auth_app  # noqa: F401

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

STREAM = {"berth_id": 999, "camera_id": 999, "vessel_id": 999}
# (method, path, JSON body, the answer once past the guard, the role needed)
ENDPOINTS = [
    ("POST", "/api/v1/recordings", STREAM, 415, "operator"),  # JSON, not multipart
    ("GET", "/api/v1/jobs/999", None, 404, "viewer"),
    ("POST", "/api/v1/jobs/999/cancel", None, 404, "operator"),
    ("POST", "/api/v1/jobs/999/retry", None, 404, "operator"),
    ("GET", "/api/v1/sources/999/motions", None, 404, "viewer"),
    ("POST", "/api/v1/streams", STREAM, 404, "operator"),
    ("GET", "/api/v1/streams", None, 200, "viewer"),
    ("GET", "/api/v1/streams/999", None, 404, "viewer"),
    ("POST", "/api/v1/streams/999/stop", None, 404, "operator"),
    ("GET", "/api/v1/streams/999/health", None, 404, "viewer"),
    ("GET", "/api/v1/berths/999/live", None, 404, "viewer"),
]
RANK = {"viewer": 0, "operator": 1, "admin": 2}


def _call(client, method: str, path: str, body, headers: dict):  # noqa: ANN001, ANN202
    return client.request(method, path, json=body, headers=headers)


def _check_all(client, role: str | None, headers: dict, anonymous_reads: bool = False) -> None:  # noqa: ANN001
    """Every endpoint: past the guard when ``role`` suffices, else 401/403."""
    for method, path, body, passed, needed in ENDPOINTS:
        answer = _call(client, method, path, body, headers)
        where = f"{method} {path} as {role or 'anonymous'}: {answer.status_code} {answer.text}"
        if role is None:
            allowed = anonymous_reads and needed == "viewer"
            expected = passed if allowed else 401
        else:
            allowed = RANK[role] >= RANK[needed]
            expected = passed if allowed else 403
        assert answer.status_code == expected, where
        if expected == 401:
            assert answer.headers["www-authenticate"].startswith("Bearer"), where
        if expected == 403:
            assert f"needs the {needed} role" in answer.json()["detail"], where


@pytest.mark.parametrize("role", ["viewer", "operator", "admin"])
def test_each_endpoint_for_each_role_by_api_key(make_auth_app, role) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    _check_all(client, role, api_key_headers(app, role))


@pytest.mark.parametrize("anonymous_role", ["none", "viewer"])
def test_each_endpoint_anonymously(make_auth_app, anonymous_role) -> None:  # noqa: ANN001
    _, client, _ = make_auth_app(anonymous_role=anonymous_role)
    _check_all(client, None, {}, anonymous_reads=anonymous_role == "viewer")


@pytest.mark.parametrize("role", ["viewer", "operator"])
def test_each_endpoint_for_a_signed_in_browser(make_auth_app, role) -> None:  # noqa: ANN001
    _, client, _ = make_auth_app()
    csrf = login(client, role)
    _check_all(client, role, csrf)
    # Without the CSRF header, a cookie-authenticated write is refused before the role.
    for method, path, body, _passed, _needed in ENDPOINTS:
        if method != "GET":
            answer = _call(client, method, path, body, {})
            assert answer.status_code == 403, (method, path, answer.text)
            assert "X-CSRF-Token" in answer.json()["detail"]


def test_every_api_route_but_sign_in_and_health_refuses_anonymous_callers(make_auth_app) -> None:  # noqa: ANN001
    """A guard against a route added without a role (this covers every helper's routers)."""
    app, client, _ = make_auth_app()
    public = {"/api/health", "/api/v1/auth/login", "/api/v1/auth/logout"}
    checked = 0
    for template, operations in app.openapi()["paths"].items():
        if not template.startswith("/api/") or template in public:
            continue
        path = re.sub(r"\{[^}]+\}", "999", template)
        for method in sorted(operations):
            answer = client.request(method.upper(), path)
            assert answer.status_code == 401, f"{method} {template}: {answer.status_code}"
            checked += 1
    assert checked >= len(ENDPOINTS) + 10  # those above, and the users and keys routes
