"""Signing in and out: password check, the log-in rate limit, session cookies.

Rate limit: failed attempts are stored in ``login_attempts`` (so that every API process
sees them). An address with ``per_email`` failures within ``window_s`` (counted since its
last success), or a client address with ``per_client`` failures within ``window_s``, is
refused with 429 and ``Retry-After`` (seconds until the oldest counted failure leaves the
window) before its password is even checked; refused attempts are not recorded, so the
lock lifts on time. The client is the peer address of the connection (behind a reverse
proxy, every request comes from the proxy: give the proxy its own limit, or put the API
behind one that forwards the address, e.g. uvicorn ``--proxy-headers``).

An unknown address, a deactivated user and a wrong password get the same answer, and an
unknown address costs one Argon2 verification as well, so neither the words nor the time
tell which addresses exist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta

from fastapi import HTTPException, Request, Response
from sqlalchemy.orm import Session

from ..db.models import User
from ..db.repositories import users as user_repo
from ..db.session import session_scope
from ..settings import Settings
from .access import CSRF_COOKIE, SESSION_COOKIE, check_csrf, now_utc, unauthorized
from .security import (csrf_token, dummy_password_hash, hash_password, needs_rehash,
                       new_session_token, sha256_hex, verify_password)

__all__ = ["LoginLimits", "DEFAULT_LIMITS", "retry_after_s", "sign_in", "sign_out",
           "check_current_password", "client_of", "BAD_CREDENTIALS"]

BAD_CREDENTIALS = "wrong e-mail address or password"
#: Attempts older than this are deleted at the next failure (kept a day for the record).
_KEEP_ATTEMPTS = timedelta(days=1)


@dataclass(frozen=True)
class LoginLimits:
    """Failures allowed per e-mail address and per client within ``window_s`` seconds."""

    per_email: int = 5
    per_client: int = 20
    window_s: float = 15 * 60.0


DEFAULT_LIMITS = LoginLimits()


def client_of(request: Request) -> str:
    """The client address a log-in attempt is counted against."""
    return (request.client.host if request.client else "unknown")[:64]


def retry_after_s(session: Session, email: str, client: str, now: datetime,
                  limits: LoginLimits) -> int | None:
    """Whole seconds until this address and client may try again; None: they may now."""
    since = now - timedelta(seconds=limits.window_s)
    waits = []
    for times, allowed in ((user_repo.failure_times(session, since, email=email),
                            limits.per_email),
                           (user_repo.failure_times(session, since, client=client),
                            limits.per_client)):
        if len(times) >= allowed:
            # The lock lifts when the allowed-th most recent failure leaves the window.
            unlock = times[-allowed] + timedelta(seconds=limits.window_s)
            waits.append(max(1, math.ceil((unlock - now).total_seconds())))
    return max(waits) if waits else None


def _checked_user(session: Session, email: str, password: str) -> User | None:
    """The active user with this address and password, or None (one Argon2 verify always)."""
    user = user_repo.get_user_by_email(session, email)
    usable = user is not None and user.active
    stored = user.password_hash if usable else dummy_password_hash()
    matches = verify_password(stored, password)
    if not (usable and matches):
        return None
    if needs_rehash(user.password_hash):
        user_repo.set_password_hash(session, user.id, hash_password(password))
    return user


@dataclass(frozen=True)
class _Outcome:
    user: User | None = None
    token: str | None = None
    retry_after_s: int | None = None


def _end_previous_session(request: Request, session: Session, now: datetime) -> None:
    """A new log-in in the same browser replaces its session (no session fixation)."""
    old = request.cookies.get(SESSION_COOKIE)
    found = old and user_repo.find_session(session, sha256_hex(old), now)
    if found:
        user_repo.revoke_session(session, found[0].id, now)


def _too_many(wait_s: int) -> HTTPException:
    return HTTPException(429, f"too many failed log-ins: try again in {wait_s} s",
                         headers={"Retry-After": str(wait_s)})


def check_current_password(request: Request, email: str, password: str) -> None:
    """403 unless ``password`` is the signed-in user's (for a password change); failures
    count against the same limit as log-ins (429), so a stolen session cannot guess it."""
    limits: LoginLimits = getattr(request.app.state, "login_limits", DEFAULT_LIMITS)
    now, client = now_utc(request), client_of(request)
    with session_scope(request.app.state.sessions) as session:
        wait = retry_after_s(session, email, client, now, limits)
        if wait is not None:
            raise _too_many(wait)
        ok = _checked_user(session, email, password) is not None
        if not ok:
            user_repo.record_login_attempt(session, email, client, False, now)
    if not ok:  # raised after the commit: the failure must be counted
        raise HTTPException(403, "the current password is wrong")


def _attempt(request: Request, email: str, password: str) -> _Outcome:
    settings: Settings = request.app.state.settings
    limits: LoginLimits = getattr(request.app.state, "login_limits", DEFAULT_LIMITS)
    now, client = now_utc(request), client_of(request)
    with session_scope(request.app.state.sessions) as session:
        wait = retry_after_s(session, email, client, now, limits)
        if wait is not None:
            return _Outcome(retry_after_s=wait)
        user = _checked_user(session, email, password)
        user_repo.record_login_attempt(session, email, client, user is not None, now)
        if user is None:
            keep = max(_KEEP_ATTEMPTS, timedelta(seconds=limits.window_s))
            user_repo.prune_login_attempts(session, now - keep)
            return _Outcome()
        _end_previous_session(request, session, now)
        user_repo.prune_sessions(session, now - _KEEP_ATTEMPTS)
        token = new_session_token()
        expires = now + timedelta(seconds=settings.session_lifetime_s)
        user_repo.create_session(session, user.id, sha256_hex(token), expires,
                                 request.headers.get("user-agent"))
        return _Outcome(user=user, token=token)


def _secure_cookies(request: Request, settings: Settings) -> bool:
    # Plain http is only trusted for the embedded set-up (a laptop, a lab PC); production
    # sits behind TLS, possibly terminated by a proxy that talks http to us.
    return not (settings.environment == "embedded" and request.url.scheme == "http")


def sign_in(request: Request, response: Response, email: str, password: str) -> User:
    """Check the password (rate-limited), open a session, set its cookies; the user.

    Raises 429 (with Retry-After) when locked, 401 on bad credentials (committed first:
    the failure must be counted).
    """
    outcome = _attempt(request, email, password)
    if outcome.retry_after_s is not None:
        raise _too_many(outcome.retry_after_s)
    if outcome.user is None or outcome.token is None:
        raise unauthorized(BAD_CREDENTIALS)
    settings: Settings = request.app.state.settings
    common = {"max_age": int(settings.session_lifetime_s), "path": "/", "samesite": "lax",
              "secure": _secure_cookies(request, settings)}
    response.set_cookie(SESSION_COOKIE, outcome.token, httponly=True, **common)
    csrf = csrf_token(settings.secret_key.get_secret_value(), outcome.token)
    response.set_cookie(CSRF_COOKIE, csrf, httponly=False, **common)
    return outcome.user


def sign_out(request: Request, response: Response) -> bool:
    """Revoke the request's session (if any) and clear its cookies; True if one was open."""
    token = request.cookies.get(SESSION_COOKIE)
    revoked = False
    if token:
        now = now_utc(request)
        with session_scope(request.app.state.sessions) as session:
            found = user_repo.find_session(session, sha256_hex(token), now)
            if found is not None:
                check_csrf(request, token)  # no forced log-out from another site
                revoked = user_repo.revoke_session(session, found[0].id, now)
    for name in (SESSION_COOKIE, CSRF_COOKIE):
        response.delete_cookie(name, path="/")
    return revoked
