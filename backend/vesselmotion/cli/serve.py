"""``vesselmotion serve`` (the API, optionally with one worker) and ``vesselmotion db``."""

from __future__ import annotations

import sys

import click

from . import main

__all__ = ["serve", "db"]


@main.command()
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to listen on.")
@click.option("--port", default=8000, show_default=True, type=click.IntRange(1, 65535))
@click.option("--with-worker", is_flag=True,
              help="Also run one Celery worker process (and, when VM_REDIS_URL is set, one live-stream "
                   "process; without Redis the streams run inside this server); all stop on Ctrl-C.")
@click.option("--worker-concurrency", default=1, show_default=True, type=click.IntRange(1),
              help="Task processes of that worker.")
def serve(host: str, port: int, with_worker: bool, worker_concurrency: int) -> None:
    """Serve the dashboard and the REST API."""
    import uvicorn

    from ..api.app import create_app
    from ..settings import load_settings
    from ..workers.supervisor import WorkerSupervisor, worker_command

    settings = load_settings()  # a bad value stops here, as one line
    app = create_app(settings)
    children = []
    if with_worker:
        children.append(("celery worker", WorkerSupervisor(worker_command(worker_concurrency))))
        if settings.redis_url:
            streams = [sys.executable, "-m", "vesselmotion.cli", "streams", "run"]
            children.append(("stream manager", WorkerSupervisor(streams)))
    for name, child in children:
        child.start()
        click.echo(f"{name} started (pid {child.pid})", err=True)
    try:
        # Live responses (SSE, the demo camera's MJPEG) never end on their own: without a
        # timeout, Ctrl-C would wait for them forever before the lifespan shutdown.
        uvicorn.run(app, host=host, port=port, log_level="info", timeout_graceful_shutdown=5)
    finally:
        for name, child in reversed(children):
            click.echo(f"stopping the {name}...", err=True)
            child.stop()


@main.group()
def db() -> None:
    """Database schema (Alembic migrations)."""


@db.command()
@click.option("--revision", default="head", show_default=True)
def upgrade(revision: str) -> None:
    """Migrate the database of the settings (VM_DATABASE_URL) up to REVISION."""
    from sqlalchemy.exc import OperationalError

    from ..db import migrate
    from ..settings import load_settings, redact_url

    settings = load_settings()
    assert settings.database_url is not None
    try:
        migrate.upgrade(settings.database_url, revision)
    except OperationalError as err:
        reason = " ".join(str(err.orig).split())
        raise migrate.MigrationError(
            f"cannot migrate {redact_url(settings.database_url)}: {reason}") from None
    click.echo(f"database at revision {revision}: {redact_url(settings.database_url)}")
