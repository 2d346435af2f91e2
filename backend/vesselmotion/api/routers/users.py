"""Users (admins manage them) and API keys (everyone manages their own; admins all).

- ``GET/POST /api/v1/users``, ``GET/PATCH /api/v1/users/{id}`` (role, active): admin; a
  user may read their own record. The last active admin cannot be demoted or deactivated.
  Deactivating a user logs out their sessions; their keys stop working while inactive.
- ``GET/POST /api/v1/users/{id}/api-keys``, ``DELETE .../api-keys/{key_id}``: the user
  themselves or an admin. The key is in the creation answer only; afterwards only its
  prefix is shown. A key acts with its owner's current role.
- ``GET /api/v1/api-keys`` (admin: everyone's), ``DELETE /api/v1/api-keys/{key_id}``
  (owner or admin).

Lists take ``?limit=&offset=&sort=`` (``sort=-created_at`` for descending) and answer
``{"items", "total", "limit", "offset"}`` (``schemas.common.Page``).
"""

from __future__ import annotations

import re
from datetime import datetime
from typing import Literal

from fastapi import APIRouter, HTTPException, Request, Response
from pydantic import BaseModel, ConfigDict, Field, field_validator
from pydantic_core import PydanticCustomError
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from ...db.models import ApiKey, User
from ...db.repositories import users as user_repo
from ..access import AdminDep, Principal, ViewerDep, forbidden, now_utc, unauthorized
from ..deps import SessionDep
from ..schemas.common import API_PREFIX, Id, IdFilter, Limit, Offset, Page, split_sort
from ..security import StrongPassword, hash_password, new_api_key

__all__ = ["router", "UserOut", "UserCreate", "UserUpdate", "ApiKeyOut", "ApiKeyCreated"]

router = APIRouter(prefix=API_PREFIX, tags=["users"])

Role = Literal["viewer", "operator", "admin"]
_EMAIL = re.compile(r"^[^@\s]+@[^@\s]+$")


UserSort = Literal["email", "-email", "id", "-id", "role", "-role", "created_at",
                   "-created_at"]
KeySort = Literal["-id", "id", "created_at", "-created_at", "last_used_at", "-last_used_at",
                  "name", "-name"]


class UserOut(BaseModel):
    """A user (never their password hash)."""

    id: int
    email: str
    role: Role
    active: bool
    created_at: datetime


class UserCreate(BaseModel):
    """A new user: e-mail address, password (at least 12 characters) and role."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"email": "ops@port.example", "password": "tide gauge mooring line", "role": "operator"}]})
    email: str = Field(max_length=320)
    password: StrongPassword
    role: Role = "viewer"

    @field_validator("email")
    @classmethod
    def _email(cls, value: str) -> str:
        value = value.strip().lower()
        if not _EMAIL.match(value):
            raise PydanticCustomError("email", "an e-mail address looks like name@host")
        return value


class UserUpdate(BaseModel):
    """What an admin may change: the role, and whether the user may sign in."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"role": "viewer"}, {"active": False}]})
    role: Role | None = None
    active: bool | None = None


class ApiKeyCreate(BaseModel):
    """A name that says what the key is for."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"name": "port SCADA poller"}]})
    name: str | None = Field(default=None, max_length=200)


class ApiKeyOut(BaseModel):
    """A key as listed: its prefix, never the key."""

    id: int
    user_id: int
    user_email: str
    name: str | None
    prefix: str = Field(description="the key starts with this (vm_<prefix>_...)")
    created_at: datetime
    last_used_at: datetime | None
    revoked_at: datetime | None


class ApiKeyCreated(ApiKeyOut):
    """A new key; ``key`` is shown in this answer only: store it now."""

    key: str


def _user_out(user: User) -> UserOut:
    return UserOut(id=user.id, email=user.email, role=user.role, active=user.active,
                   created_at=user.created_at)


def _key_out(key: ApiKey, email: str) -> ApiKeyOut:
    return ApiKeyOut(id=key.id, user_id=key.user_id, user_email=email, name=key.name,
                     prefix=f"vm_{key.prefix}_", created_at=key.created_at,
                     last_used_at=key.last_used_at, revoked_at=key.revoked_at)


def _self_or_admin(principal: Principal, user_id: int) -> None:
    if principal.role == "admin" or principal.user_id == user_id:
        return
    if not principal.authenticated:
        raise unauthorized("log in or send an API key to manage API keys")
    raise forbidden(f"{principal.email} may manage only their own user and keys "
                    "(or be an admin)")


def _existing_user(session: Session, user_id: int) -> User:
    user = user_repo.get_user(session, user_id)
    if user is None:
        raise HTTPException(404, f"user {user_id} does not exist")
    return user


@router.get("/users", response_model=Page[UserOut])
def list_users(principal: AdminDep, session: SessionDep, limit: Limit = 50, offset: Offset = 0,
               sort: UserSort = "email") -> Page[UserOut]:
    """Every user, a page at a time (admin); ``sort`` with a leading ``-``: descending."""
    column, descending = split_sort(sort)
    page = user_repo.page_users(session, column, descending, limit, offset)
    return Page[UserOut](items=[_user_out(u) for u in page.items], total=page.total,
                         limit=limit, offset=offset)


@router.post("/users", status_code=201, response_model=UserOut,
             responses={409: {"description": "the e-mail address is taken"}})
def create_user(body: UserCreate, principal: AdminDep, session: SessionDep) -> UserOut:
    """Add a user (admin)."""
    if user_repo.get_user_by_email(session, body.email) is not None:
        raise HTTPException(409, f"a user with the address {body.email} exists")
    try:
        user = user_repo.create_user(session, body.email, hash_password(body.password),
                                     role=body.role)
    except IntegrityError:  # created by a concurrent request since the check above
        raise HTTPException(409, f"a user with the address {body.email} exists") from None
    return _user_out(user)


@router.get("/users/{user_id}", response_model=UserOut)
def get_user(user_id: Id, principal: ViewerDep, session: SessionDep) -> UserOut:
    """One user (admin, or the user themselves)."""
    _self_or_admin(principal, user_id)
    return _user_out(_existing_user(session, user_id))


@router.patch("/users/{user_id}", response_model=UserOut,
              responses={409: {"description": "would leave no active admin"}})
def update_user(user_id: Id, body: UserUpdate, principal: AdminDep, session: SessionDep,
                request: Request) -> UserOut:
    """Change a user's role or deactivate/reactivate them (admin)."""
    user = _existing_user(session, user_id)
    demoted = body.role is not None and body.role != "admin"
    disabled = body.active is False
    if user.role == "admin" and user.active and (demoted or disabled) \
            and user_repo.count_admins(session) <= 1:
        raise HTTPException(409, f"{user.email} is the last active admin: make another "
                                 "admin first")
    if body.role is not None:
        user_repo.set_user_role(session, user_id, body.role)
    if body.active is not None:
        user_repo.set_user_active(session, user_id, body.active)
        if not body.active:
            user_repo.revoke_user_sessions(session, user_id, now_utc(request))
    return _user_out(user)


@router.get("/users/{user_id}/api-keys", response_model=Page[ApiKeyOut])
def list_user_keys(user_id: Id, principal: ViewerDep, session: SessionDep, limit: Limit = 50,
                   offset: Offset = 0, sort: KeySort = "-id") -> Page[ApiKeyOut]:
    """A user's keys, revoked ones too (prefixes only), newest first by default."""
    _self_or_admin(principal, user_id)
    _existing_user(session, user_id)
    return _key_page(session, sort, limit, offset, user_id)


def _key_page(session: Session, sort: str, limit: int, offset: int,
              user_id: int | None) -> Page[ApiKeyOut]:
    column, descending = split_sort(sort)
    page = user_repo.page_api_keys(session, column, descending, limit, offset, user_id)
    emails = user_repo.emails_by_id(session, {k.user_id for k in page.items})
    return Page[ApiKeyOut](items=[_key_out(k, emails[k.user_id]) for k in page.items],
                           total=page.total, limit=limit, offset=offset)


@router.post("/users/{user_id}/api-keys", status_code=201, response_model=ApiKeyCreated)
def create_user_key(user_id: Id, body: ApiKeyCreate, principal: ViewerDep,
                    session: SessionDep) -> ApiKeyCreated:
    """A new key for the user; the answer is the only time the key is shown."""
    _self_or_admin(principal, user_id)
    user = _existing_user(session, user_id)
    made = new_api_key()
    key = user_repo.create_api_key(session, user.id, made.prefix, made.key_hash, body.name)
    return ApiKeyCreated(**_key_out(key, user.email).model_dump(), key=made.key)


def _revoke(session: Session, principal: Principal, key_id: int, user_id: int | None,
            request: Request) -> Response:
    key = user_repo.get_api_key(session, key_id)
    if key is None or (user_id is not None and key.user_id != user_id):
        raise HTTPException(404, f"API key {key_id} does not exist"
                                 + ("" if user_id is None else f" for user {user_id}"))
    _self_or_admin(principal, key.user_id)
    user_repo.revoke_api_key(session, key_id, now_utc(request))  # twice is harmless
    return Response(status_code=204)


@router.delete("/users/{user_id}/api-keys/{key_id}", status_code=204)
def revoke_user_key(user_id: Id, key_id: Id, principal: ViewerDep, session: SessionDep,
                    request: Request) -> Response:
    """Revoke one of the user's keys: it is refused from now on."""
    _self_or_admin(principal, user_id)
    return _revoke(session, principal, key_id, user_id, request)


@router.get("/api-keys", response_model=Page[ApiKeyOut])
def list_all_keys(principal: AdminDep, session: SessionDep, limit: Limit = 50,
                  offset: Offset = 0, sort: KeySort = "-id",
                  user_id: IdFilter = None) -> Page[ApiKeyOut]:
    """Everyone's keys (admin), or one user's with ``?user_id=``."""
    return _key_page(session, sort, limit, offset, user_id)


@router.delete("/api-keys/{key_id}", status_code=204)
def revoke_key(key_id: Id, principal: ViewerDep, session: SessionDep,
               request: Request) -> Response:
    """Revoke a key (its owner or an admin)."""
    return _revoke(session, principal, key_id, None, request)
