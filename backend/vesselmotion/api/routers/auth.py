"""Browser sign-in: ``/api/v1/auth/login``, ``/logout``, ``/me`` and ``/password``.

Log-in sets two cookies: ``vm_session`` (HttpOnly, SameSite=Lax, Secure unless the
embedded set-up is reached over plain http) and ``vm_csrf`` (readable by the page's
JavaScript), whose value must come back as ``X-CSRF-Token`` on every POST, PUT, PATCH and
DELETE that relies on the cookie. See ``api/login.py`` for the rate limit.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from ...db.repositories import users as user_repo
from ..access import PrincipalDep, ViewerDep, now_utc, unauthorized
from ..deps import SessionDep
from ..job_schemas import API_PREFIX
from ..login import BAD_CREDENTIALS, check_current_password, sign_in, sign_out
from ..security import StrongPassword, hash_password

__all__ = ["router", "LoginIn", "UserBrief", "MeOut"]

router = APIRouter(prefix=f"{API_PREFIX}/auth", tags=["auth"])


class LoginIn(BaseModel):
    """An e-mail address and password."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={
        "examples": [{"email": "ops@port.example", "password": "correct horse battery"}]})
    email: str = Field(min_length=3, max_length=320)
    password: str = Field(min_length=1, max_length=1024)


class UserBrief(BaseModel):
    """Who signed in."""

    id: int
    email: str
    role: str


class MeOut(BaseModel):
    """Who the request acts for; ``id`` and ``email`` are null when anonymous."""

    id: int | None
    email: str | None
    role: str
    via: str


class PasswordChange(BaseModel):
    """The current password and the new one (at least 12 characters)."""

    model_config = ConfigDict(extra="forbid")
    current_password: str = Field(min_length=1, max_length=1024)
    new_password: StrongPassword


_LOGIN_RESPONSES = {401: {"description": BAD_CREDENTIALS},
                    429: {"description": "too many failed log-ins; see Retry-After"}}


@router.post("/login", response_model=UserBrief, responses=_LOGIN_RESPONSES)
def login(body: LoginIn, request: Request, response: Response) -> UserBrief:
    """Sign in; sets the ``vm_session`` and ``vm_csrf`` cookies."""
    user = sign_in(request, response, body.email, body.password)
    return UserBrief(id=user.id, email=user.email, role=user.role)


@router.post("/logout", status_code=204)
def logout(request: Request, response: Response) -> Response:
    """Revoke this browser session and clear its cookies (harmless when not signed in)."""
    sign_out(request, response)
    response.status_code = 204
    return response


@router.get("/me", response_model=MeOut)
def me(principal: PrincipalDep) -> MeOut:
    """Who this request acts for and how it was authenticated."""
    return MeOut(id=principal.user_id, email=principal.email, role=principal.role,
                 via=principal.via)


@router.post("/password", status_code=204)
def change_password(body: PasswordChange, principal: ViewerDep, session: SessionDep,
                    request: Request) -> Response:
    """Change one's own password; every session of the user is then logged out."""
    if principal.user_id is None or principal.email is None:
        raise unauthorized("log in to change your password")
    check_current_password(request, principal.email, body.current_password)
    user = user_repo.get_user(session, principal.user_id)
    if user is None:
        raise unauthorized("log in to change your password")
    user_repo.set_password_hash(session, user.id, hash_password(body.new_password))
    user_repo.revoke_user_sessions(session, user.id, now_utc(request))
    return Response(status_code=204)
