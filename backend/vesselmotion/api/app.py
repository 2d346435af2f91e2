"""The application factory: ``create_app(settings)``.

Everything the app holds (engine, session factory, Celery client, settings) is created
here from the settings and kept on ``app.state``; nothing is read from globals.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from .. import __version__
from ..db.migrate import MigrationError, head_revision
from ..db.session import engine_from_settings, session_factory
from ..settings import Settings, load_settings, redact_url
from ..workers.celery_app import create_celery
from .errors import install_error_handlers
from .routers import health
from .routers import jobs, recordings
from .routers import live, streams

__all__ = ["create_app", "frontend_dir"]

log = logging.getLogger(__name__)


def frontend_dir() -> Path | None:
    """``frontend/`` of the source tree (or of the working directory), None if absent."""
    for base in (Path(__file__).resolve().parents[3], Path.cwd()):
        if (base / "frontend" / "index.html").is_file():
            return base / "frontend"
    return None


def _schema_head() -> str | None:
    try:
        return head_revision()
    except MigrationError as err:
        log.warning("cannot check the schema revision: %s", err)
        return None


def _limit_uploads(app: FastAPI, max_bytes: int) -> None:
    @app.middleware("http")
    async def refuse_large_bodies(request: Request, call_next):  # noqa: ANN001, ANN202
        length = request.headers.get("content-length")
        if length and length.isdigit() and int(length) > max_bytes:
            return JSONResponse({"detail": f"request body of {length} bytes exceeds "
                                           f"VM_MAX_UPLOAD_BYTES={max_bytes}"}, status_code=413)
        return await call_next(request)


def create_app(settings: Settings | None = None) -> FastAPI:
    """A configured FastAPI app (settings read from the environment when not given)."""
    settings = settings or load_settings()
    engine = engine_from_settings(settings)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        log.info("database %s, broker %s", redact_url(settings.database_url or ""),
                 redact_url(settings.broker_url or ""))
        yield
        engine.dispose()

    app = FastAPI(title="VesselMotion", version=__version__, lifespan=lifespan)
    app.state.settings = settings
    app.state.engine = engine
    app.state.sessions = session_factory(engine)
    app.state.celery = create_celery(settings)
    app.state.schema_head = _schema_head()
    install_error_handlers(app)
    _limit_uploads(app, settings.max_upload_bytes)
    app.include_router(health.router)
    app.include_router(recordings.router)
    app.include_router(jobs.router)
    app.include_router(streams.router)
    app.include_router(live.router)
    static = frontend_dir()
    if static is not None:
        # Mounted last: API routes take precedence over files.
        app.mount("/", StaticFiles(directory=static, html=True), name="frontend")
    else:
        log.warning("frontend/ not found: only the API is served")
    return app
