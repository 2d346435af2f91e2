"""Users and API keys. Hashing is the caller's (the API's auth module); only hashes arrive."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..base import utcnow
from ..models import USER_ROLES, ApiKey, User

__all__ = ["create_user", "get_user", "get_user_by_email", "list_users", "set_user_active",
           "create_api_key", "find_api_key", "touch_api_key", "revoke_api_key",
           "list_api_keys", "count_admins"]


def create_user(session: Session, email: str, password_hash: str, role: str = "viewer") -> User:
    """Add a user; the e-mail address is stored lower-case."""
    if role not in USER_ROLES:
        raise ValueError(f"role must be one of {USER_ROLES}, got {role!r}")
    user = User(email=email.strip().lower(), password_hash=password_hash, role=role, active=True)
    session.add(user)
    session.flush()
    return user


def get_user(session: Session, user_id: int) -> User | None:
    """The user with this id, or None."""
    return session.get(User, user_id)


def get_user_by_email(session: Session, email: str) -> User | None:
    """The user with this e-mail address (any case), or None."""
    return session.scalar(select(User).where(User.email == email.strip().lower()))


def list_users(session: Session) -> list[User]:
    """Every user, by e-mail address."""
    return list(session.scalars(select(User).order_by(User.email)))


def set_user_active(session: Session, user_id: int, active: bool) -> User | None:
    """Enable or disable a user; None when it does not exist."""
    user = session.get(User, user_id)
    if user is not None:
        user.active = active
        session.flush()
    return user


def create_api_key(session: Session, user_id: int, prefix: str, key_hash: str,
                   name: str | None = None) -> ApiKey:
    """Store a new key's public prefix and hash."""
    key = ApiKey(user_id=user_id, prefix=prefix, key_hash=key_hash, name=name)
    session.add(key)
    session.flush()
    return key


def find_api_key(session: Session, prefix: str) -> tuple[ApiKey, User] | None:
    """The unrevoked key with this prefix and its active owner, or None."""
    query = (select(ApiKey, User).join(User, User.id == ApiKey.user_id)
             .where(ApiKey.prefix == prefix, ApiKey.revoked_at.is_(None), User.active.is_(True)))
    row = session.execute(query).first()
    return None if row is None else (row[0], row[1])


def touch_api_key(session: Session, key_id: int, at: datetime | None = None) -> None:
    """Record that a key was just used."""
    key = session.get(ApiKey, key_id)
    if key is not None:
        key.last_used_at = at or utcnow()
        session.flush()


def revoke_api_key(session: Session, key_id: int, at: datetime | None = None) -> bool:
    """Revoke a key; False when it does not exist or was revoked before."""
    key = session.get(ApiKey, key_id)
    if key is None or key.revoked_at is not None:
        return False
    key.revoked_at = at or utcnow()
    session.flush()
    return True


def list_api_keys(session: Session, user_id: int) -> list[ApiKey]:
    """A user's keys (revoked ones too), newest first."""
    query = select(ApiKey).where(ApiKey.user_id == user_id).order_by(ApiKey.id.desc())
    return list(session.scalars(query))


def count_admins(session: Session) -> int:
    """How many active admins exist (the last one must not be demoted or disabled)."""
    query = select(func.count()).select_from(User).where(User.role == "admin",
                                                         User.active.is_(True))
    return int(session.scalar(query) or 0)
