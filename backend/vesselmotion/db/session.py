"""Engines and sessions from Settings; the commit happens at the caller's boundary.

SQLite connections get ``journal_mode=WAL`` (readers never block the writer),
``foreign_keys=ON`` (SQLite ignores foreign keys otherwise), ``busy_timeout`` (a second
process waits for the write lock instead of failing at once) and ``synchronous=NORMAL``
(safe with WAL; a power cut may lose the last commits, never corrupt the file).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event, make_url
from sqlalchemy.orm import Session, sessionmaker

from ..settings import Settings

__all__ = ["make_engine", "engine_from_settings", "session_factory", "session_scope",
           "SQLITE_BUSY_TIMEOUT_MS"]

SQLITE_BUSY_TIMEOUT_MS = 30_000


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
        cursor.execute("PRAGMA synchronous=NORMAL")
    finally:
        cursor.close()


def make_engine(url: str, **kwargs: Any) -> Engine:
    """An engine for ``url`` (SQLite or PostgreSQL through psycopg 3).

    The folder of a SQLite file is created when missing; ``kwargs`` go to
    ``sqlalchemy.create_engine``.
    """
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            Path(parsed.database).expanduser().parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, **kwargs)
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    kwargs.setdefault("pool_pre_ping", True)
    # An unreachable server must fail a request (or /api/health) in seconds, not hang it.
    connect_args = {"connect_timeout": 10, **kwargs.pop("connect_args", {})}
    return create_engine(url, connect_args=connect_args, **kwargs)


def engine_from_settings(settings: Settings, **kwargs: Any) -> Engine:
    """The engine of ``settings.database_url``."""
    assert settings.database_url is not None  # filled in by Settings' validator
    return make_engine(settings.database_url, **kwargs)


def session_factory(engine: Engine) -> sessionmaker[Session]:
    """Sessions bound to ``engine``; objects stay readable after commit."""
    return sessionmaker(bind=engine, expire_on_commit=False)


@contextmanager
def session_scope(factory: sessionmaker[Session]) -> Iterator[Session]:
    """A unit of work: commit when the block ends normally, roll back on any error."""
    session = factory()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()
