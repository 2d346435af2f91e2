"""Who is asking, and may they: the :class:`Principal` of a request and the role guards.

A request is authenticated by, in this order:

1. ``Authorization: Bearer vm_<prefix>_<secret>`` (an API key, for machines). A header
   that is present but wrong is refused (401); it never falls back to the cookie.
2. the ``vm_session`` cookie (a browser session, after ``POST /api/v1/auth/login``).
   A state-changing request (POST, PUT, PATCH, DELETE) so authenticated must also carry
   ``X-CSRF-Token`` equal to the ``vm_csrf`` cookie, which is bound to the session (403
   otherwise). API-key requests need no CSRF token: no browser sends them on its own.
3. nobody: the anonymous principal with ``VM_ANONYMOUS_ROLE`` ("viewer" by default when
   embedded, "none" in production, which refuses with 401).

Routes declare what they need with ``principal: ViewerDep`` / ``OperatorDep`` /
``AdminDep``; roles are ordered viewer < operator < admin. Not authenticated (or only
anonymously, below the route's role) -> 401 with ``WWW-Authenticate``; authenticated but
too low a role -> 403.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Annotated

from fastapi import Depends, FastAPI, HTTPException, Request
from fastapi.security import APIKeyCookie, HTTPAuthorizationCredentials, HTTPBearer
from starlette.middleware.cors import CORSMiddleware

from ..db.base import utcnow
from ..db.models import USER_ROLES
from ..db.repositories import users as user_repo
from ..db.session import session_scope
from ..settings import Settings
from .security import csrf_token, same_secret, sha256_hex, split_api_key

__all__ = ["Principal", "ROLE_RANK", "SESSION_COOKIE", "CSRF_COOKIE", "CSRF_HEADER",
           "current_principal", "require_role", "require_viewer", "require_operator",
           "require_admin", "ViewerDep", "OperatorDep", "AdminDep", "PrincipalDep",
           "unauthorized", "forbidden", "check_csrf", "now_utc", "install_cors", "UNSAFE_METHODS"]

SESSION_COOKIE = "vm_session"
CSRF_COOKIE = "vm_csrf"
CSRF_HEADER = "X-CSRF-Token"
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
ROLE_RANK = {role: rank for rank, role in enumerate(USER_ROLES)}  # viewer < operator < admin
_WWW_AUTHENTICATE = 'Bearer realm="vesselmotion"'
#: last_used_at / last_seen_at are written at most this often (not a write per request).
_TOUCH_EVERY = timedelta(seconds=60)


@dataclass(frozen=True)
class Principal:
    """Who a request acts for.

    ``user_id`` and ``email`` are None for the anonymous principal; ``via`` is "session",
    "api_key" or "anonymous".
    """

    user_id: int | None
    email: str | None
    role: str
    via: str

    @property
    def authenticated(self) -> bool:
        """True for a signed-in user or an API key; False for the anonymous principal."""
        return self.via != "anonymous"

    def at_least(self, role: str) -> bool:
        """True when this principal's role is ``role`` or above."""
        return ROLE_RANK[self.role] >= ROLE_RANK[role]


def unauthorized(detail: str, error: str | None = None) -> HTTPException:
    """401 with the ``WWW-Authenticate`` challenge (``error`` as in RFC 6750)."""
    challenge = _WWW_AUTHENTICATE + (f', error="{error}"' if error else "")
    return HTTPException(401, detail, headers={"WWW-Authenticate": challenge})


def forbidden(detail: str) -> HTTPException:
    """403: authenticated, but not allowed."""
    return HTTPException(403, detail)


def now_utc(request: Request) -> datetime:
    """The current time for access decisions (``app.state.clock`` when a test injects one)."""
    clock: Callable[[], datetime] | None = getattr(request.app.state, "clock", None)
    return clock() if clock is not None else utcnow()


def _from_api_key(request: Request, header: str) -> Principal:
    scheme, _, credential = header.strip().partition(" ")
    if scheme.lower() != "bearer" or not credential.strip():
        raise unauthorized("the Authorization header must be 'Bearer vm_<prefix>_<secret>' "
                           "(an API key)", "invalid_request")
    key = credential.strip()
    prefix = split_api_key(key)
    if prefix is None:
        raise unauthorized("the bearer token is not a VesselMotion API key "
                           "(vm_<prefix>_<secret>)", "invalid_token")
    now = now_utc(request)
    with session_scope(request.app.state.sessions) as session:
        found = user_repo.find_api_key(session, prefix)
        if found is None or not same_secret(found[0].key_hash, sha256_hex(key)):
            raise unauthorized("the API key is unknown, revoked, or its user is deactivated",
                               "invalid_token")
        api_key, user = found
        if api_key.last_used_at is None or now - api_key.last_used_at >= _TOUCH_EVERY:
            user_repo.touch_api_key(session, api_key.id, at=now)
        return Principal(user.id, user.email, user.role, "api_key")


def _from_session(request: Request, token: str) -> Principal | None:
    now = now_utc(request)
    with session_scope(request.app.state.sessions) as session:
        found = user_repo.find_session(session, sha256_hex(token), now)
        if found is None:
            return None
        row, user = found
        if row.last_seen_at is None or now - row.last_seen_at >= _TOUCH_EVERY:
            user_repo.touch_session(session, row.id, now)
        return Principal(user.id, user.email, user.role, "session")


def check_csrf(request: Request, token: str) -> None:
    """403 unless a state-changing request carries the CSRF token of session ``token``."""
    if request.method not in UNSAFE_METHODS:
        return
    sent = request.headers.get(CSRF_HEADER, "")
    settings: Settings = request.app.state.settings
    expected = csrf_token(settings.secret_key.get_secret_value(), token)
    if not sent:
        raise forbidden(f"{request.method} with a session cookie needs the {CSRF_HEADER} "
                        f"header, set to the value of the {CSRF_COOKIE} cookie")
    if not same_secret(sent, expected):
        raise forbidden(f"the {CSRF_HEADER} header does not match this session's "
                        f"{CSRF_COOKIE} cookie: log in again")


# Declared for the OpenAPI schema (the "Authorize" button of /docs, fuzzers); the
# credentials themselves are read from the request below, with our own errors.
_BEARER_DOC = HTTPBearer(auto_error=False, scheme_name="apiKey",
                         bearerFormat="vm_<prefix>_<secret>",
                         description="An API key: `Authorization: Bearer vm_<prefix>_<secret>`")
_COOKIE_DOC = APIKeyCookie(name=SESSION_COOKIE, auto_error=False, scheme_name="session",
                           description="The browser session cookie set by POST /api/v1/auth/login "
                                       f"(writes also need the {CSRF_HEADER} header)")


def current_principal(request: Request,
                      _bearer: HTTPAuthorizationCredentials | None = Depends(_BEARER_DOC),
                      _cookie: str | None = Depends(_COOKIE_DOC)) -> Principal:
    """The principal of this request (see the module docstring); 401/403 when refused."""
    header = request.headers.get("authorization")
    if header is not None:
        return _from_api_key(request, header)
    token = request.cookies.get(SESSION_COOKIE)
    if token:
        principal = _from_session(request, token)
        if principal is not None:
            check_csrf(request, token)
            return principal
    settings: Settings = request.app.state.settings
    if settings.anonymous_role == "viewer":
        return Principal(None, None, "viewer", "anonymous")
    if token:
        raise unauthorized("the session has expired or was logged out: log in again",
                           "invalid_token")
    raise unauthorized("authentication required: log in (POST /api/v1/auth/login) or send "
                       "'Authorization: Bearer <API key>'")


PrincipalDep = Annotated[Principal, Depends(current_principal)]


def require_role(role: str) -> Callable[[Principal], Principal]:
    """A dependency admitting principals of ``role`` or above."""
    if role not in ROLE_RANK:
        raise ValueError(f"role must be one of {USER_ROLES}, got {role!r}")

    def guard(principal: PrincipalDep) -> Principal:
        if principal.at_least(role):
            return principal
        if not principal.authenticated:
            raise unauthorized(f"this needs the {role} role: log in or send an API key")
        raise forbidden(f"this needs the {role} role; {principal.email} is {principal.role}")

    guard.__name__ = f"require_{role}"
    return guard


require_viewer = require_role("viewer")
require_operator = require_role("operator")
require_admin = require_role("admin")

ViewerDep = Annotated[Principal, Depends(require_viewer)]
OperatorDep = Annotated[Principal, Depends(require_operator)]
AdminDep = Annotated[Principal, Depends(require_admin)]


def install_cors(app: FastAPI, settings: Settings) -> None:
    """Allow cross-origin requests from ``VM_CORS_ORIGINS`` only (none by default)."""
    origins = settings.cors_origin_list
    if not origins:
        return  # no middleware: no Access-Control-* header is ever sent
    app.add_middleware(CORSMiddleware, allow_origins=origins, allow_credentials=True,
                       allow_methods=["GET", "POST", "PUT", "PATCH", "DELETE"],
                       allow_headers=["Authorization", "Content-Type", CSRF_HEADER],
                       max_age=600)
