"""Shared fixtures: databases on both backends, the real Redis, a clean environment.

PostgreSQL and Redis are named by ``VM_TEST_POSTGRES_URL`` (default
postgresql+psycopg://postgres@127.0.0.1:5432/test) and ``VM_TEST_REDIS_URL`` (default
redis://127.0.0.1:6379/15). When one is unreachable its tests are skipped with the
reason, unless ``VM_REQUIRE_SERVICES=1`` (CI), where they fail.

Each PostgreSQL test gets a schema of its own (``search_path`` in the URL) that is dropped
afterwards; each SQLite test a file in its own temporary folder.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from functools import cache
from pathlib import Path
from urllib.parse import quote

import pytest

# Session-wide synthetic clips for the engine's end-to-end tests.
pytest_plugins = ["synth_clips"]

DEFAULT_POSTGRES_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
DEFAULT_REDIS_URL = "redis://127.0.0.1:6379/15"


def postgres_url() -> str:
    """The PostgreSQL database the tests may create schemas in (through psycopg 3)."""
    url = os.environ.get("VM_TEST_POSTGRES_URL", DEFAULT_POSTGRES_URL)
    for bare in ("postgres://", "postgresql://"):
        if url.startswith(bare):
            url = "postgresql+psycopg://" + url[len(bare):]
    return url


def redis_url() -> str:
    """The Redis database the tests may flush (db 15 by default)."""
    return os.environ.get("VM_TEST_REDIS_URL", DEFAULT_REDIS_URL)


def services_required() -> bool:
    """True in CI: an unreachable service is a failure, not a skip."""
    return os.environ.get("VM_REQUIRE_SERVICES", "") == "1"


def service_unavailable(reason: str) -> None:
    """Skip the test with ``reason`` (fail instead when services are required)."""
    if services_required():
        pytest.fail(f"{reason} (VM_REQUIRE_SERVICES=1)")
    pytest.skip(reason)


@cache
def _postgres_problem() -> str | None:
    import psycopg
    from sqlalchemy import make_url

    url = make_url(postgres_url()).set(drivername="postgresql")
    try:
        psycopg.connect(url.render_as_string(hide_password=False), connect_timeout=3).close()
    except Exception as err:  # noqa: BLE001 - any failure means "not reachable"
        return f"PostgreSQL at {url.render_as_string()} unreachable: {' '.join(str(err).split())}"
    return None


@cache
def _redis_problem() -> str | None:
    import redis

    try:
        redis.Redis.from_url(redis_url(), socket_connect_timeout=3).ping()
    except Exception as err:  # noqa: BLE001
        return f"Redis at {redis_url()} unreachable: {err}"
    return None


def require_postgres() -> str:
    """The PostgreSQL URL, or skip/fail the test when it is unreachable."""
    problem = _postgres_problem()
    if problem:
        service_unavailable(problem)
    return postgres_url()


def require_redis() -> str:
    """The Redis URL, or skip/fail the test when it is unreachable."""
    problem = _redis_problem()
    if problem:
        service_unavailable(problem)
    return redis_url()


def _run_sql(url: str, statement: str) -> None:
    from sqlalchemy import create_engine, text

    engine = create_engine(url, isolation_level="AUTOCOMMIT")
    try:
        with engine.connect() as connection:
            connection.execute(text(statement))
    finally:
        engine.dispose()


@pytest.fixture
def pg_schema_url() -> Iterator[str]:
    """A URL whose connections live in a fresh, empty PostgreSQL schema."""
    base = require_postgres()
    schema = f"t_{uuid.uuid4().hex[:12]}"
    _run_sql(base, f"CREATE SCHEMA {schema}")
    sep = "&" if "?" in base else "?"
    try:
        yield f"{base}{sep}options={quote(f'-csearch_path={schema}')}"
    finally:
        _run_sql(base, f"DROP SCHEMA IF EXISTS {schema} CASCADE")


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """An empty database: a SQLite file, or a fresh PostgreSQL schema."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'test.db'}"
    return request.getfixturevalue("pg_schema_url")


@pytest.fixture
def migrated_url(db_url: str) -> str:
    """``db_url`` migrated to the head revision."""
    from vesselmotion.db import migrate

    migrate.upgrade(db_url)
    return db_url


@pytest.fixture
def engine(migrated_url: str):  # noqa: ANN201 - sqlalchemy.Engine
    """An engine on the migrated database, disposed afterwards."""
    from vesselmotion.db.session import make_engine

    eng = make_engine(migrated_url)
    yield eng
    eng.dispose()


@pytest.fixture
def session(engine):  # noqa: ANN001, ANN201 - sqlalchemy types
    """A session on the migrated database; rolled back and closed afterwards."""
    from vesselmotion.db.session import session_factory

    sess = session_factory(engine)()
    yield sess
    sess.rollback()
    sess.close()


@pytest.fixture
def redis_test_url() -> str:
    """The test Redis database, flushed so that no message of an earlier run is left."""
    import redis

    url = require_redis()
    redis.Redis.from_url(url).flushdb()
    return url


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """No VM_ service variables and no .env file: the settings see only what a test sets.

    The working directory becomes an empty temporary folder; it is returned.
    """
    for name in list(os.environ):
        if name.upper().startswith("VM_") and not name.upper().startswith("VM_TEST_") \
                and name.upper() != "VM_REQUIRE_SERVICES":
            monkeypatch.delenv(name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


class WorkerProcess:
    """A real ``celery -A vesselmotion.workers.celery_app worker`` in its own process group."""

    def __init__(self, env: dict[str, str], log_path: Path) -> None:
        import subprocess
        import sys

        celery = str(Path(sys.executable).with_name("celery"))
        self.log_path = log_path
        self._log = log_path.open("wb")
        self.process = subprocess.Popen(
            [celery, "-A", "vesselmotion.workers.celery_app", "worker", "--loglevel", "INFO",
             "--concurrency", "1", "--without-mingle", "--without-gossip"],
            env=env, stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)

    def log_tail(self, lines: int = 30) -> str:
        """The last lines of the worker's output (for failure messages)."""
        self._log.flush()
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])

    def stop(self) -> None:
        """SIGTERM the whole group (parent and pool children), SIGKILL if it lingers."""
        import signal
        import subprocess

        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGTERM)
                self.process.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(5)
            except ProcessLookupError:
                pass
        self._log.close()


@pytest.fixture
def start_worker(tmp_path: Path):  # noqa: ANN201 - a factory
    """``start_worker(settings_env) -> WorkerProcess``; every worker is stopped afterwards."""
    started: list[WorkerProcess] = []

    def start(variables: dict[str, str]) -> WorkerProcess:
        env = {k: v for k, v in os.environ.items() if not k.upper().startswith("VM_")}
        env.update(variables)
        worker = WorkerProcess(env, tmp_path / f"worker{len(started)}.log")
        started.append(worker)
        return worker

    yield start
    for worker in started:
        worker.stop()
