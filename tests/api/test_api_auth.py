"""Signing in: password hashes, sessions and their cookies, CSRF, API keys, the log-in rate
limit, CORS. Every test runs on SQLite and PostgreSQL (the state lives in the database)."""

from __future__ import annotations

import hashlib
import hmac
from http.cookies import SimpleCookie

import pytest
from argon2 import PasswordHasher
from auth_support import (TEST_PASSWORD, api_key_headers, fast_argon2, login,  # noqa: F401
                          make_auth_app, make_user, new_key_for)
from sqlalchemy import select

from vesselmotion.api.login import LoginLimits
from vesselmotion.db.models import User, UserSession
from vesselmotion.db.repositories import users as user_repo
from vesselmotion.db.session import session_scope

LOGIN = "/api/v1/auth/login"
ME = "/api/v1/auth/me"
LOGOUT = "/api/v1/auth/logout"
KEYS = "/api/v1/users/{}/api-keys"


def _cookies(response) -> dict[str, SimpleCookie]:  # noqa: ANN001
    """The response's Set-Cookie headers, parsed, by cookie name."""
    parsed = {}
    for header in response.headers.get_list("set-cookie"):
        jar = SimpleCookie()
        jar.load(header)
        parsed.update({name: morsel for name, morsel in jar.items()})
    return parsed


def _sign_in(client, email: str, password: str = TEST_PASSWORD):  # noqa: ANN001, ANN202
    return client.post(LOGIN, json={"email": email, "password": password})


def _stored(app, model, **where):  # noqa: ANN001, ANN202
    with session_scope(app.state.sessions) as session:
        return list(session.scalars(select(model).filter_by(**where)))


def test_passwords_are_stored_as_argon2id_and_verify(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    admin = api_key_headers(app, "admin")
    made = client.post("/api/v1/users", headers=admin,
                       json={"email": "Ana@Port.example", "password": "mooring line tension"})
    assert made.status_code == 201, made.text
    [user] = _stored(app, User, email="ana@port.example")
    assert user.password_hash.startswith("$argon2id$v=19$")  # (test-sized parameters)
    assert "mooring" not in user.password_hash
    hasher = PasswordHasher()  # the library itself, not our wrapper
    assert hasher.verify(user.password_hash, "mooring line tension")
    with pytest.raises(Exception):  # noqa: B017 - argon2's VerifyMismatchError
        hasher.verify(user.password_hash, "mooring line tension!")
    assert _sign_in(client, "ANA@port.example", "mooring line tension").status_code == 200


def test_login_sets_the_session_and_csrf_cookies(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    _, email = make_user(app, "operator", password=TEST_PASSWORD)
    answer = _sign_in(client, email)
    assert answer.status_code == 200
    assert set(answer.json()) == {"id", "email", "role"} and answer.json()["role"] == "operator"
    cookies = _cookies(answer)
    session, csrf = cookies["vm_session"], cookies["vm_csrf"]
    assert session["httponly"] and not csrf["httponly"]  # the page's script reads vm_csrf
    assert session["samesite"] == csrf["samesite"] == "lax"
    assert not session["secure"]  # embedded on plain http (a lab PC): Secure would lose it
    assert int(session["max-age"]) == 12 * 3600
    # Only the SHA-256 of the token is stored; the CSRF token is HMAC(secret, token).
    [row] = _stored(app, UserSession, user_id=answer.json()["id"])
    assert row.token_hash == hashlib.sha256(session.value.encode()).hexdigest()
    secret = app.state.settings.secret_key.get_secret_value().encode()
    assert csrf.value == hmac.new(secret, session.value.encode(), hashlib.sha256).hexdigest()
    me = client.get(ME).json()
    assert me == {"id": answer.json()["id"], "email": email, "role": "operator", "via": "session"}


@pytest.mark.parametrize(("environment", "base_url"), [("embedded", "https://testserver"),
                                                       ("production", "http://testserver")])
def test_cookies_are_secure_except_embedded_on_plain_http(make_auth_app, environment,  # noqa: ANN001
                                                          base_url) -> None:
    extra = {"secret_key": "k" * 16 + "Xy3#pQ9!zR7&mW2$"} if environment == "production" else {}
    app, client, _ = make_auth_app(base_url=base_url, environment=environment, **extra)
    _, email = make_user(app, "viewer", password=TEST_PASSWORD)
    cookies = _cookies(_sign_in(client, email))
    assert cookies["vm_session"]["secure"] and cookies["vm_csrf"]["secure"]


def test_unknown_address_and_wrong_password_get_the_same_answer(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    _, email = make_user(app, "viewer", password=TEST_PASSWORD)
    wrong = _sign_in(client, email, "not the password at all")
    unknown = _sign_in(client, "nobody@port.example", TEST_PASSWORD)
    assert wrong.status_code == unknown.status_code == 401
    assert wrong.json() == unknown.json() == {"detail": "wrong e-mail address or password"}
    assert wrong.headers["www-authenticate"].startswith("Bearer")
    assert "vm_session" not in _cookies(wrong)
    with session_scope(app.state.sessions) as session:
        user_repo.set_user_active(session, user_repo.get_user_by_email(session, email).id, False)
    assert _sign_in(client, email).json() == wrong.json()  # deactivated: same words


def test_logout_revokes_the_session(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    csrf = login(client, "viewer")
    token = client.cookies.get("vm_session")
    assert client.post(LOGOUT).status_code == 403  # a forced log-out from another site: no
    assert client.get(ME).status_code == 200
    out = client.post(LOGOUT, headers=csrf)
    assert out.status_code == 204
    assert _cookies(out)["vm_session"]["max-age"] == "0"  # the browser forgets it
    [row] = _stored(app, UserSession)
    assert row.revoked_at is not None
    # The same token sent again (a copy of the cookie) is refused.
    client.cookies.set("vm_session", token)
    again = client.get(ME)
    assert again.status_code == 401 and "logged out" in again.json()["detail"]
    assert client.post(LOGOUT).status_code == 204  # harmless when not signed in


def test_a_session_expires_after_its_lifetime(make_auth_app) -> None:  # noqa: ANN001
    app, client, clock = make_auth_app(session_lifetime_s=3600)
    login(client, "viewer")
    clock.advance(3599)
    assert client.get(ME).status_code == 200
    clock.advance(2)
    assert client.get(ME).status_code == 401


def test_state_changing_cookie_requests_need_the_csrf_header(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    csrf = login(client, "viewer")
    me = client.get(ME).json()
    url = KEYS.format(me["id"])
    missing = client.post(url, json={})
    assert missing.status_code == 403 and "X-CSRF-Token" in missing.json()["detail"]
    forged = client.post(url, json={}, headers={"X-CSRF-Token": "0" * 64})
    assert forged.status_code == 403
    assert client.get(url).status_code == 200  # reading needs none
    assert client.post(url, json={}, headers=csrf).status_code == 201
    # The token of another session does not do: it is bound to its own session.
    other = make_auth_app()[1]
    other_csrf = login(other, "viewer")
    assert client.post(url, json={}, headers=other_csrf).status_code == 403


def test_api_key_requests_need_no_csrf_token(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    user_id, _ = make_user(app, "viewer")
    key = {"Authorization": f"Bearer {new_key_for(app, user_id)}"}
    made = client.post(KEYS.format(user_id), json={"name": "second"}, headers=key)
    assert made.status_code == 201
    assert client.get(ME, headers=key).json()["via"] == "api_key"


def test_an_api_key_is_shown_once_stored_hashed_and_refused_once_revoked(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    user_id, _ = make_user(app, "operator")
    first = {"Authorization": f"Bearer {new_key_for(app, user_id)}"}
    made = client.post(KEYS.format(user_id), json={"name": "scada"}, headers=first).json()
    key = made["key"]
    prefix = key.split("_")[1]
    assert key.startswith("vm_") and len(key) >= 50 and made["prefix"] == f"vm_{prefix}_"
    listed = client.get(KEYS.format(user_id), headers=first).json()
    assert listed["total"] == 2 and key not in str(listed)  # only the prefix afterwards
    assert {k["prefix"] for k in listed["items"]} >= {made["prefix"]}
    [stored] = [k for k in user_repo.list_api_keys(app.state.sessions(), user_id)
                if k.prefix == prefix]
    assert stored.key_hash == hashlib.sha256(key.encode()).hexdigest()
    headers = {"Authorization": f"Bearer {key}"}
    assert client.get(ME, headers=headers).json()["role"] == "operator"
    assert client.delete(f"/api/v1/api-keys/{made['id']}", headers=headers).status_code == 204
    refused = client.get(ME, headers=headers)
    assert refused.status_code == 401
    assert refused.headers["www-authenticate"] == 'Bearer realm="vesselmotion", error="invalid_token"'
    assert client.get(ME, headers=first).status_code == 200  # the other key still works


@pytest.mark.parametrize(("header", "error"), [
    ("Bearer not-a-key", "invalid_token"),
    ("Bearer vm_0123456789ab_made-up-secret", "invalid_token"),
    ("Basic dXNlcjpwYXNz", "invalid_request"),
    ("Bearer", "invalid_request"),
])
def test_bad_credentials_are_401_with_a_challenge(make_auth_app, header, error) -> None:  # noqa: ANN001
    _, client, _ = make_auth_app()
    answer = client.get(ME, headers={"Authorization": header})
    assert answer.status_code == 401
    assert answer.headers["www-authenticate"] == f'Bearer realm="vesselmotion", error="{error}"'
    assert "Traceback" not in answer.text


def test_a_deactivated_users_key_and_session_stop_working(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    admin = api_key_headers(app, "admin")
    login(client, "operator")
    me = client.get(ME).json()
    key = {"Authorization": f"Bearer {new_key_for(app, me['id'])}"}
    assert client.patch(f"/api/v1/users/{me['id']}", json={"active": False},
                        headers=admin).status_code == 200
    assert client.get(ME, headers=key).status_code == 401
    assert client.get(ME).status_code == 401


def test_without_credentials_anonymous_gets_the_configured_role(make_auth_app) -> None:  # noqa: ANN001
    _, closed, _ = make_auth_app()
    refused = closed.get(ME)
    assert refused.status_code == 401 and refused.headers["www-authenticate"] == \
        'Bearer realm="vesselmotion"'
    _, open_, _ = make_auth_app(anonymous_role="viewer")
    assert open_.get(ME).json() == {"id": None, "email": None, "role": "viewer",
                                    "via": "anonymous"}


def test_five_failures_lock_an_address_until_the_window_passes(make_auth_app) -> None:  # noqa: ANN001
    app, client, clock = make_auth_app()
    _, email = make_user(app, "viewer", password=TEST_PASSWORD)
    for _ in range(5):
        assert _sign_in(client, email, "guess number n").status_code == 401
        clock.advance(60)
    # 5 failures at t = 0, 60, ..., 240 s; now t = 300 s: the first leaves at 900 s.
    locked = _sign_in(client, email)  # even the right password
    assert locked.status_code == 429 and locked.headers["retry-after"] == "600"
    clock.advance(599)
    assert _sign_in(client, email).headers["retry-after"] == "1"
    clock.advance(1)
    assert _sign_in(client, email).status_code == 200
    # The success wiped the slate for this address: four new failures do not lock it ...
    for _ in range(4):
        clock.advance(1)
        assert _sign_in(client, email, "wrong again").status_code == 401
    assert _sign_in(client, email).status_code == 200
    # ... and five after that success do.
    for _ in range(5):
        clock.advance(1)
        assert _sign_in(client, email, "wrong again").status_code == 401
    assert _sign_in(client, email).status_code == 429


def test_one_client_trying_many_addresses_is_locked(make_auth_app) -> None:  # noqa: ANN001
    app, client, clock = make_auth_app()
    app.state.login_limits = LoginLimits(per_email=5, per_client=3, window_s=900)
    _, email = make_user(app, "viewer", password=TEST_PASSWORD)
    for n in range(3):
        assert _sign_in(client, f"user{n}@port.example", "x").status_code == 401
    locked = _sign_in(client, email)
    assert locked.status_code == 429 and locked.headers["retry-after"] == "900"
    assert "try again in 900 s" in locked.json()["detail"]
    clock.advance(900)
    assert _sign_in(client, email).status_code == 200


def test_changing_ones_password_logs_out_every_session(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    csrf = login(client, "viewer")
    email = client.get(ME).json()["email"]
    body = {"current_password": "not it", "new_password": "a brand new passphrase"}
    assert client.post("/api/v1/auth/password", json=body, headers=csrf).status_code == 403
    body["current_password"] = TEST_PASSWORD
    short = client.post("/api/v1/auth/password", json={**body, "new_password": "short"},
                        headers=csrf)
    assert short.status_code == 422 and short.json()["detail"][0]["loc"] == ["body", "new_password"]
    assert client.post("/api/v1/auth/password", json=body, headers=csrf).status_code == 204
    assert client.get(ME).status_code == 401
    assert _sign_in(client, email).status_code == 401
    assert _sign_in(client, email, "a brand new passphrase").status_code == 200


def test_cors_is_closed_unless_an_origin_is_configured(make_auth_app) -> None:  # noqa: ANN001
    preflight = {"Origin": "https://dash.port.example", "Access-Control-Request-Method": "POST",
                 "Access-Control-Request-Headers": "X-CSRF-Token"}
    _, closed, _ = make_auth_app()
    for answer in (closed.get(ME, headers={"Origin": preflight["Origin"]}),
                   closed.options(LOGIN, headers=preflight)):
        assert "access-control-allow-origin" not in answer.headers
    _, opened, _ = make_auth_app(cors_origins="https://dash.port.example")
    simple = opened.get(ME, headers={"Origin": preflight["Origin"]})  # a 401 too
    assert simple.headers["access-control-allow-origin"] == "https://dash.port.example"
    assert simple.headers["access-control-allow-credentials"] == "true"
    allowed = opened.options(LOGIN, headers=preflight)
    assert allowed.status_code == 200 and "x-csrf-token" in \
        allowed.headers["access-control-allow-headers"].lower()
    other = opened.get(ME, headers={"Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in other.headers


def test_the_production_hasher_is_argon2id_with_the_rfc_9106_parameters() -> None:
    from vesselmotion.api.security import hash_password, needs_rehash, verify_password

    stored = hash_password("mooring line tension")
    # RFC 9106, section 4, second recommended option: 64 MiB, 3 passes, 4 lanes.
    assert stored.startswith("$argon2id$v=19$m=65536,t=3,p=4$")
    assert verify_password(stored, "mooring line tension")
    assert not verify_password(stored, "Mooring line tension")
    assert not verify_password("not a hash", "anything") and needs_rehash("not a hash")
    weak = PasswordHasher(time_cost=1, memory_cost=1024, parallelism=1).hash("x" * 12)
    assert needs_rehash(weak) and not needs_rehash(stored)


def test_a_hash_with_old_parameters_is_renewed_at_login(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    old = PasswordHasher(time_cost=2, memory_cost=2048, parallelism=1).hash(TEST_PASSWORD)
    _, email = make_user(app, "viewer")
    with session_scope(app.state.sessions) as session:
        user = user_repo.get_user_by_email(session, email)
        user_repo.set_password_hash(session, user.id, old)
    assert _sign_in(client, email).status_code == 200
    [user] = _stored(app, User, email=email)
    assert user.password_hash.startswith("$argon2id$v=19$m=1024,t=1,p=1$")  # today's (test) ones
    assert PasswordHasher().verify(user.password_hash, TEST_PASSWORD)


def test_logging_in_again_replaces_the_browsers_session(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    _, email = make_user(app, "viewer", password=TEST_PASSWORD)
    _sign_in(client, email)
    first = client.cookies.get("vm_session")
    _sign_in(client, email)
    assert client.cookies.get("vm_session") != first
    rows = sorted(_stored(app, UserSession), key=lambda r: r.id)
    assert [r.revoked_at is not None for r in rows] == [True, False]


def test_guessing_the_current_password_counts_against_the_limit(make_auth_app) -> None:  # noqa: ANN001
    app, client, clock = make_auth_app()
    app.state.login_limits = LoginLimits(per_email=2, per_client=20, window_s=900)
    csrf = login(client, "viewer")
    clock.advance(1)  # failures after the log-in's success
    body = {"current_password": "guess", "new_password": "a brand new passphrase"}
    for _ in range(2):
        assert client.post("/api/v1/auth/password", json=body, headers=csrf).status_code == 403
    body["current_password"] = TEST_PASSWORD
    locked = client.post("/api/v1/auth/password", json=body, headers=csrf)
    assert locked.status_code == 429 and locked.headers["retry-after"] == "900"
