"""Run the Alembic migrations (``migrations/`` at the repository root) from code.

``vesselmotion db upgrade``, the tests and the benchmark use these; ``alembic upgrade
head`` (docker-compose) reads the same ``alembic.ini`` and ``migrations/env.py``.
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine

from ..errors import VesselMotionError

__all__ = ["MigrationError", "alembic_config", "upgrade", "downgrade", "head_revision",
           "current_revision", "find_alembic_ini", "schema_status"]


class MigrationError(VesselMotionError):
    """The migrations cannot be found or run."""


def find_alembic_ini() -> Path:
    """``alembic.ini`` of the working directory, else of the source tree."""
    candidates = [Path.cwd() / "alembic.ini", Path(__file__).resolve().parents[3] / "alembic.ini"]
    for path in candidates:
        if path.is_file():
            return path
    raise MigrationError(f"alembic.ini not found (looked at {', '.join(map(str, candidates))}); "
                         "run from the repository root")


def alembic_config(url: str | None = None) -> Config:
    """The Alembic configuration; ``url`` overrides the database of the Settings."""
    config = Config(str(find_alembic_ini()))
    if url is not None:
        config.attributes["database_url"] = url
    return config


def upgrade(url: str | None = None, revision: str = "head") -> None:
    """Migrate the database at ``url`` (default: from Settings) up to ``revision``."""
    command.upgrade(alembic_config(url), revision)


def downgrade(url: str | None = None, revision: str = "base") -> None:
    """Migrate the database at ``url`` down to ``revision``."""
    command.downgrade(alembic_config(url), revision)


def head_revision() -> str:
    """The newest revision of the migration scripts."""
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    if head is None:
        raise MigrationError("the migrations folder holds no revision")
    return head


def current_revision(engine: Engine) -> str | None:
    """The revision the database at ``engine`` is at (None: not migrated)."""
    with engine.connect() as connection:
        return MigrationContext.configure(connection).get_current_revision()


def schema_status(engine: Engine, expected_head: str | None) -> str:
    """"ok" when the database answers and is migrated to ``expected_head``, else why not."""
    try:
        revision = current_revision(engine)
    except Exception as err:  # noqa: BLE001 - a health probe reports, it does not raise
        text = " ".join(str(err).split())[:300]
        return f"unreachable ({type(err).__name__}: {text})"
    if revision is None:
        return "not migrated: run `vesselmotion db upgrade`"
    if expected_head is not None and revision != expected_head:
        return (f"schema at revision {revision}, the code expects {expected_head}: "
                "run `vesselmotion db upgrade`")
    return "ok"
