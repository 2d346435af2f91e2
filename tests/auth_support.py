"""Authentication for API tests: a user of a role with an API key, or signed in by cookie.

- ``api_key_headers(app, role)`` -> ``{"Authorization": "Bearer vm_..."}``: a new user of
  that role (no usable password) and a key, straight through the repositories (fast: no
  Argon2). Works with any client of ``app``; needs no CSRF header.
- ``login(client, role)`` -> ``{"X-CSRF-Token": ...}``: a new user of that role signs in
  through ``POST /api/v1/auth/login``; the client keeps the cookies, and the returned
  header must go with its POST/PUT/PATCH/DELETE requests.
- fixture ``make_auth_app`` (import it into the test module): ``make(**settings) ->
  (app, client, clock)`` on ``migrated_url`` (SQLite and PostgreSQL), anonymous refused,
  with an injected :class:`Clock` and fast Argon2 parameters (fixture ``fast_argon2``).

Apps of tests that check refusals should be created with ``anonymous_role="none"``
(the embedded default lets anonymous requests read). Production settings make the
cookies Secure: give such a TestClient ``base_url="https://testserver"``.
"""

from __future__ import annotations

import itertools
import uuid
from datetime import datetime, timedelta, timezone

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from vesselmotion.api.access import CSRF_COOKIE, CSRF_HEADER
from vesselmotion.api.app import create_app
from vesselmotion.api.security import hash_password, new_api_key
from vesselmotion.db.repositories import users as user_repo
from vesselmotion.db.session import session_scope
from vesselmotion.settings import load_settings

__all__ = ["TEST_PASSWORD", "api_key_headers", "login", "make_user", "new_key_for",
           "ROLES", "Clock", "make_auth_app", "fast_argon2"]

ROLES = ("viewer", "operator", "admin")
#: The password of users made by ``login`` / ``make_user(..., password=True)``.
TEST_PASSWORD = "correct horse battery staple"
#: Not an Argon2 hash: such a user cannot sign in with any password (API key only).
_NO_PASSWORD = "!no-password"
_counter = itertools.count(1)


def _email(role: str) -> str:
    return f"{role}-{next(_counter)}-{uuid.uuid4().hex[:6]}@test.example"


def make_user(app: FastAPI, role: str, password: str | None = None,
              email: str | None = None) -> tuple[int, str]:
    """Create a user of ``role`` (with ``password``, or none usable); (id, email)."""
    stored = hash_password(password) if password is not None else _NO_PASSWORD
    with session_scope(app.state.sessions) as session:
        user = user_repo.create_user(session, email or _email(role), stored, role=role)
        return user.id, user.email


def new_key_for(app: FastAPI, user_id: int, name: str | None = "test") -> str:
    """A new API key of an existing user (the key itself, as shown once)."""
    made = new_api_key()
    with session_scope(app.state.sessions) as session:
        user_repo.create_api_key(session, user_id, made.prefix, made.key_hash, name=name)
    return made.key


def api_key_headers(app: FastAPI, role: str) -> dict[str, str]:
    """Headers authenticating as a new user of ``role`` by API key."""
    user_id, _ = make_user(app, role)
    return {"Authorization": f"Bearer {new_key_for(app, user_id)}"}


def login(client: TestClient, role: str) -> dict[str, str]:
    """Sign a new user of ``role`` in through the endpoint; the CSRF header to send."""
    _, email = make_user(client.app, role, password=TEST_PASSWORD)
    answer = client.post("/api/v1/auth/login", json={"email": email, "password": TEST_PASSWORD})
    assert answer.status_code == 200, answer.text
    token = client.cookies.get(CSRF_COOKIE)
    assert token, "log-in set no vm_csrf cookie (a Secure cookie over http?)"
    return {CSRF_HEADER: token}


class Clock:
    """A settable clock for ``app.state.clock`` (rate limits and expiry without sleeping)."""

    def __init__(self, start: datetime | None = None) -> None:
        self.now = start or datetime(2025, 6, 1, 12, 0, tzinfo=timezone.utc)

    def __call__(self) -> datetime:
        return self.now

    def advance(self, seconds: float) -> None:
        """Move the clock forward by ``seconds``."""
        self.now += timedelta(seconds=seconds)


@pytest.fixture
def fast_argon2(monkeypatch: pytest.MonkeyPatch) -> None:
    """Argon2id with test-sized parameters (1 MiB, t=1) instead of 64 MiB, t=3: the same
    code path in a few milliseconds. The production parameters have a test of their own."""
    from argon2 import PasswordHasher

    from vesselmotion.api import security

    monkeypatch.setattr(security, "_hasher",
                        PasswordHasher(time_cost=1, memory_cost=1024, parallelism=1))


@pytest.fixture
def make_auth_app(clean_env, migrated_url, fast_argon2):  # noqa: ANN001, ANN201 - a factory
    """``make(**settings) -> (app, client, clock)`` on the migrated database (both backends).

    Anonymous requests are refused unless ``anonymous_role`` is given; the app's clock is
    the returned :class:`Clock`. Clients are closed afterwards.
    """
    clients: list[TestClient] = []

    def make(base_url: str = "http://testserver", **overrides):  # noqa: ANN202
        overrides.setdefault("anonymous_role", "none")
        settings = load_settings(env_file=None, data_dir=clean_env / "data",
                                 database_url=migrated_url, **overrides)
        app = create_app(settings)
        clock = Clock()
        app.state.clock = clock
        client = TestClient(app, base_url=base_url)
        clients.append(client)
        return app, client, clock

    yield make
    for client in clients:
        client.close()
