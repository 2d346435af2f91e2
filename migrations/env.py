"""Alembic environment: the database comes from the VesselMotion settings.

``config.attributes["database_url"]`` (set by ``vesselmotion.db.migrate``) overrides the
settings; ``config.attributes["connection"]`` runs on a connection the caller owns.
"""

from __future__ import annotations

import logging
from logging.config import fileConfig

from alembic import context
from alembic.util import CommandError
from sqlalchemy import pool

from vesselmotion.db.models import Base
from vesselmotion.db.session import make_engine
from vesselmotion.settings import SettingsError, load_settings

config = context.config
# Configure logging only for the `alembic` command itself, never inside a host process.
if config.config_file_name and not logging.getLogger().handlers:
    fileConfig(config.config_file_name, disable_existing_loggers=False)

target_metadata = Base.metadata


def _database_url() -> str:
    url = config.attributes.get("database_url")
    if url:
        return str(url)
    try:
        settings = load_settings()
    except SettingsError as err:
        raise CommandError(str(err)) from None
    assert settings.database_url is not None
    return settings.database_url


def _run(connection) -> None:  # noqa: ANN001 - alembic's own type
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        # SQLite cannot ALTER most things: later migrations rebuild tables in batches.
        render_as_batch=connection.dialect.name == "sqlite",
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_offline() -> None:
    context.configure(url=_database_url(), target_metadata=target_metadata,
                      literal_binds=True, dialect_opts={"paramstyle": "named"})
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    engine = make_engine(_database_url(), poolclass=pool.NullPool)
    try:
        with engine.connect() as connection:
            _run(connection)
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
