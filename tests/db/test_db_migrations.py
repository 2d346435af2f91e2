"""The migration creates exactly the models' schema on both databases, and drops it."""

from __future__ import annotations

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect, text

from vesselmotion.db import migrate
from vesselmotion.db.models import Base
from vesselmotion.db.session import make_engine

EXPECTED_TABLES = {
    "berths", "cameras", "camera_credentials", "camera_calibrations", "vessels", "targets",
    "sources", "processing_jobs", "job_ranges", "motion_samples", "motion_sample_blocks",
    "alarm_events", "webhook_subscriptions", "webhook_deliveries", "webhook_attempts",
    "webhook_allowlist", "users", "api_keys",
    "user_sessions", "login_attempts", "berth_ukc",
}


def _tables(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            return set(inspect(connection).get_table_names()) - {"alembic_version"}
    finally:
        engine.dispose()


def test_upgrade_creates_every_table_and_downgrade_removes_them(db_url: str) -> None:
    assert _tables(db_url) == set()
    migrate.upgrade(db_url)
    assert _tables(db_url) == EXPECTED_TABLES
    migrate.downgrade(db_url, "base")
    assert _tables(db_url) == set()
    migrate.upgrade(db_url)  # and the way up works again after a full downgrade
    assert _tables(db_url) == EXPECTED_TABLES


def test_migrated_schema_equals_the_models(migrated_url: str) -> None:
    engine = make_engine(migrated_url)
    try:
        with engine.connect() as connection:
            context = MigrationContext.configure(
                connection, opts={"compare_type": True, "compare_server_default": True})
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()


def test_models_list_exactly_the_expected_tables() -> None:
    assert set(Base.metadata.tables) == EXPECTED_TABLES


def test_database_reports_the_head_revision(migrated_url: str) -> None:
    engine = make_engine(migrated_url)
    try:
        assert migrate.current_revision(engine) == migrate.head_revision()
        assert migrate.schema_status(engine, migrate.head_revision()) == "ok"
        assert "expects" in migrate.schema_status(engine, "9999")
    finally:
        engine.dispose()


def test_unmigrated_database_says_how_to_migrate(db_url: str) -> None:
    engine = make_engine(db_url)
    try:
        assert migrate.schema_status(engine, migrate.head_revision()) == (
            "not migrated: run `vesselmotion db upgrade`")
    finally:
        engine.dispose()


def test_sqlite_connections_use_wal_foreign_keys_and_busy_timeout(tmp_path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'sub' / 'x.db'}")
    try:
        with engine.connect() as connection:
            def pragma(name: str):
                return connection.execute(text(f"PRAGMA {name}")).scalar()

            assert pragma("journal_mode") == "wal"
            assert pragma("foreign_keys") == 1
            assert pragma("busy_timeout") == 30_000
            assert pragma("synchronous") == 1  # NORMAL
    finally:
        engine.dispose()
