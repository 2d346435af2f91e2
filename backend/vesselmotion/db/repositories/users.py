"""Users, API keys, browser sessions and log-in attempts.

Hashing is the caller's (``api/security.py``); only hashes arrive here.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session

from ..base import utcnow
from ..models import USER_ROLES, ApiKey, LoginAttempt, User, UserSession
from ._paging import Page, Sort, paged

__all__ = ["create_user", "get_user", "get_user_by_email", "list_users", "set_user_active",
           "set_user_role", "set_password_hash", "page_users", "USER_SORTS", "emails_by_id",
           "create_api_key", "find_api_key", "touch_api_key", "revoke_api_key", "get_api_key",
           "list_api_keys", "page_api_keys", "API_KEY_SORTS", "count_admins",
           "create_session", "find_session", "touch_session", "revoke_session",
           "revoke_user_sessions", "prune_sessions", "record_login_attempt", "failure_times", "prune_login_attempts"]

#: Sort keys of :func:`page_users`.
USER_SORTS = {"id": User.id, "email": User.email, "role": User.role,
              "created_at": User.created_at}
#: Sort keys of :func:`page_api_keys`.
API_KEY_SORTS = {"id": ApiKey.id, "created_at": ApiKey.created_at,
                 "last_used_at": ApiKey.last_used_at, "name": ApiKey.name}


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


def page_users(session: Session, sort: str = "email", descending: bool = False,
               limit: int = 50, offset: int = 0) -> Page[User]:
    """One page of users (``sort`` one of USER_SORTS) and how many there are in all."""
    return paged(session, select(User), User.id, Sort(USER_SORTS[sort], descending), limit,
                 offset)


def emails_by_id(session: Session, user_ids: set[int]) -> dict[int, str]:
    """The e-mail addresses of these users, by id."""
    if not user_ids:
        return {}
    rows = session.execute(select(User.id, User.email).where(User.id.in_(user_ids)))
    return {row[0]: row[1] for row in rows}


def _update_user(session: Session, user_id: int, **values) -> User | None:
    user = session.get(User, user_id)
    if user is not None:
        for name, value in values.items():
            setattr(user, name, value)
        session.flush()
    return user


def set_user_role(session: Session, user_id: int, role: str) -> User | None:
    """Change a user's role; None when the user does not exist."""
    if role not in USER_ROLES:
        raise ValueError(f"role must be one of {USER_ROLES}, got {role!r}")
    return _update_user(session, user_id, role=role)


def set_password_hash(session: Session, user_id: int, password_hash: str) -> User | None:
    """Replace a user's password hash; None when the user does not exist."""
    return _update_user(session, user_id, password_hash=password_hash)


def set_user_active(session: Session, user_id: int, active: bool) -> User | None:
    """Enable or disable a user; None when it does not exist."""
    return _update_user(session, user_id, active=active)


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


def get_api_key(session: Session, key_id: int) -> ApiKey | None:
    """The key with this id (revoked or not), or None."""
    return session.get(ApiKey, key_id)


def page_api_keys(session: Session, sort: str = "id", descending: bool = True,
                  limit: int = 50, offset: int = 0,
                  user_id: int | None = None) -> Page[ApiKey]:
    """One page of keys (of one user, or everyone's; ``sort`` one of API_KEY_SORTS)."""
    query = select(ApiKey)
    if user_id is not None:
        query = query.where(ApiKey.user_id == user_id)
    return paged(session, query, ApiKey.id, Sort(API_KEY_SORTS[sort], descending), limit,
                 offset)


def list_api_keys(session: Session, user_id: int) -> list[ApiKey]:
    """A user's keys (revoked ones too), newest first."""
    query = select(ApiKey).where(ApiKey.user_id == user_id).order_by(ApiKey.id.desc())
    return list(session.scalars(query))


def count_admins(session: Session) -> int:
    """How many active admins exist (the last one must not be demoted or disabled)."""
    query = select(func.count()).select_from(User).where(User.role == "admin",
                                                         User.active.is_(True))
    return int(session.scalar(query) or 0)


def create_session(session: Session, user_id: int, token_hash: str, expires_at: datetime,
                   user_agent: str | None = None) -> UserSession:
    """Store a new browser session by its token's hash."""
    row = UserSession(user_id=user_id, token_hash=token_hash, expires_at=expires_at,
                      user_agent=(user_agent or None) and user_agent[:300])
    session.add(row)
    session.flush()
    return row


def find_session(session: Session, token_hash: str,
                 now: datetime) -> tuple[UserSession, User] | None:
    """The unrevoked, unexpired session with this hash and its active user, or None."""
    query = (select(UserSession, User).join(User, User.id == UserSession.user_id)
             .where(UserSession.token_hash == token_hash, UserSession.revoked_at.is_(None),
                    UserSession.expires_at > now, User.active.is_(True)))
    row = session.execute(query).first()
    return None if row is None else (row[0], row[1])


def touch_session(session: Session, session_id: int, at: datetime) -> None:
    """Record that a session was just used."""
    session.execute(update(UserSession).where(UserSession.id == session_id)
                    .values(last_seen_at=at))


def revoke_session(session: Session, session_id: int, at: datetime) -> bool:
    """Revoke one session (log-out); False when it was revoked before."""
    result = session.execute(update(UserSession)
                             .where(UserSession.id == session_id,
                                    UserSession.revoked_at.is_(None))
                             .values(revoked_at=at))
    return bool(result.rowcount)


def revoke_user_sessions(session: Session, user_id: int, at: datetime) -> int:
    """Revoke every open session of a user (new password, deactivation); how many."""
    result = session.execute(update(UserSession)
                             .where(UserSession.user_id == user_id,
                                    UserSession.revoked_at.is_(None))
                             .values(revoked_at=at))
    return int(result.rowcount or 0)


def prune_sessions(session: Session, before: datetime) -> int:
    """Forget sessions that expired or were revoked before ``before``; how many."""
    result = session.execute(delete(UserSession).where(
        (UserSession.expires_at < before) | (UserSession.revoked_at < before)))
    return int(result.rowcount or 0)


def record_login_attempt(session: Session, email: str, client: str, success: bool,
                         at: datetime) -> None:
    """Remember one log-in attempt (the e-mail address as typed, lower-cased)."""
    session.add(LoginAttempt(email=email.strip().lower()[:320], client=client[:64],
                             success=success, at=at))
    session.flush()


def failure_times(session: Session, since: datetime, *, email: str | None = None,
                  client: str | None = None) -> list[datetime]:
    """Times (oldest first) of failed attempts after ``since`` for an address or a client.

    For an address, failures before its latest success are not counted: the owner who got
    in has shown who they are.
    """
    query = select(LoginAttempt.at).where(LoginAttempt.success.is_(False),
                                          LoginAttempt.at > since)
    if email is not None:
        email = email.strip().lower()
        last_ok = session.scalar(select(func.max(LoginAttempt.at))
                                 .where(LoginAttempt.email == email,
                                        LoginAttempt.success.is_(True),
                                        LoginAttempt.at >= since))
        query = query.where(LoginAttempt.email == email)
        if last_ok is not None:
            query = query.where(LoginAttempt.at > last_ok)
    if client is not None:
        query = query.where(LoginAttempt.client == client)
    return list(session.scalars(query.order_by(LoginAttempt.at)))


def prune_login_attempts(session: Session, before: datetime) -> int:
    """Forget attempts older than ``before``; how many."""
    result = session.execute(delete(LoginAttempt).where(LoginAttempt.at < before))
    return int(result.rowcount or 0)
