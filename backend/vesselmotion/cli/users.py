"""``vesselmotion users``: the first admin (there is no default password), listing, resets.

Passwords are typed twice at a hidden prompt, or read from the first line of standard
input with ``--password-stdin`` (for scripts: ``printf '%s\\n' "$PW" | vesselmotion users
create-admin ops@port.example --password-stdin``). They are never taken as an argument,
which would leave them in the shell history and the process list.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import click

from ..errors import VesselMotionError
from . import main

__all__ = ["users", "UsersCommandError"]

_EMAIL = re.compile(r"^[^@\s]+@[^@\s]+$")


class UsersCommandError(VesselMotionError):
    """A users command cannot do what was asked; the message says why and what to do."""


@contextmanager
def _session() -> Iterator:
    """A unit of work on the settings' database, refused when it is not migrated."""
    from ..db.migrate import head_revision, schema_status
    from ..db.session import engine_from_settings, session_factory, session_scope
    from ..settings import load_settings

    settings = load_settings()
    engine = engine_from_settings(settings)
    try:
        status = schema_status(engine, head_revision())
        if status != "ok":
            raise UsersCommandError(f"database: {status}")
        with session_scope(session_factory(engine)) as session:
            yield session
    finally:
        engine.dispose()


def _password(from_stdin: bool) -> str:
    """The new password (prompted twice, or the first line of stdin), checked for strength."""
    from ..api.security import WeakPasswordError, check_password_strength

    if from_stdin:
        password = sys.stdin.readline().rstrip("\r\n")
    else:
        password = click.prompt("Password", hide_input=True, confirmation_prompt=True,
                                err=True)
    try:
        check_password_strength(password)
    except WeakPasswordError as err:
        raise UsersCommandError(f"password refused: {err}") from None
    return password


def _email(value: str) -> str:
    email = value.strip().lower()
    if not _EMAIL.match(email):
        raise UsersCommandError(f"{value!r} is not an e-mail address (name@host)")
    return email


_STDIN_HELP = "Read the password from the first line of standard input instead of prompting."


@main.group()
def users() -> None:
    """Users of the API and dashboard (roles viewer, operator, admin)."""


@users.command("create-admin")
@click.argument("email")
@click.option("--password-stdin", is_flag=True, help=_STDIN_HELP)
def create_admin(email: str, password_stdin: bool) -> None:
    """Create an admin who signs in with EMAIL (the first admin is made this way)."""
    from ..api.security import hash_password
    from ..db.repositories import users as user_repo

    email = _email(email)
    password = _password(password_stdin)
    with _session() as session:
        if user_repo.get_user_by_email(session, email) is not None:
            raise UsersCommandError(f"{email} exists already: give them the admin role in "
                                    "the dashboard, or `vesselmotion users reset-password`")
        user = user_repo.create_user(session, email, hash_password(password), role="admin")
        click.echo(f"admin {user.email} created (id {user.id})")


@users.command("list")
def list_users() -> None:
    """Every user: id, e-mail address, role, whether active, when created (UTC)."""
    from ..db.repositories import users as user_repo

    with _session() as session:
        rows = user_repo.list_users(session)
        if not rows:
            click.echo("no users: create the first with `vesselmotion users create-admin EMAIL`")
            return
        width = max(len(u.email) for u in rows)
        click.echo(f"{'id':>5}  {'email':<{width}}  {'role':<8}  {'active':<6}  created")
        for u in rows:
            click.echo(f"{u.id:>5}  {u.email:<{width}}  {u.role:<8}  "
                       f"{'yes' if u.active else 'no':<6}  {u.created_at:%Y-%m-%d %H:%M}")


@users.command("reset-password")
@click.argument("email")
@click.option("--password-stdin", is_flag=True, help=_STDIN_HELP)
def reset_password(email: str, password_stdin: bool) -> None:
    """Set a new password for EMAIL; their browser sessions are logged out."""
    from ..api.security import hash_password
    from ..db.base import utcnow
    from ..db.repositories import users as user_repo

    email = _email(email)
    with _session() as session:  # asked first, so nobody types a password in vain
        if user_repo.get_user_by_email(session, email) is None:
            raise UsersCommandError(f"no user {email}: see `vesselmotion users list`")
    password = _password(password_stdin)
    with _session() as session:
        user = user_repo.get_user_by_email(session, email)
        if user is None:
            raise UsersCommandError(f"no user {email} any more: see `vesselmotion users list`")
        user_repo.set_password_hash(session, user.id, hash_password(password))
        ended = user_repo.revoke_user_sessions(session, user.id, utcnow())
        click.echo(f"password of {user.email} changed; {ended} session(s) logged out")
