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
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from .. import __version__
from ..db.migrate import MigrationError, head_revision
from ..db.session import engine_from_settings, session_factory
from ..settings import Settings, load_settings, redact_url
from ..workers.celery_app import create_celery
from .access import install_cors
from .errors import install_error_handlers
from .routers import health
from .routers import analysis, ukc
from .routers import frames
from .routers import jobs, recordings
from .routers import live, streams
from .routers import auth, users
from .routers import berths, calibrations, cameras, exports, motions, sources, statistics, vessels
from .routers import alarms, webhooks

__all__ = ["create_app", "frontend_dir"]

log = logging.getLogger(__name__)


def frontend_dir() -> Path | None:
    """``frontend/`` of the source tree (or of the working directory), None if absent."""
    for base in (Path(__file__).resolve().parents[3], Path.cwd()):
        if (base / "frontend" / "index.html").is_file():
            return base / "frontend"
    return None


def plotly_js() -> Path | None:
    """plotly.min.js of the installed plotly package (the dashboard's charts), None if absent."""
    import importlib.util

    spec = importlib.util.find_spec("plotly")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "package_data" / "plotly.min.js"
    return path if path.is_file() else None


def _serve_vendor(app: FastAPI) -> None:
    # Served from the installed package, never from a CDN: a control room may be offline.
    path = plotly_js()

    @app.get("/vendor/plotly.min.js", include_in_schema=False, response_model=None)
    def plotly_min_js() -> FileResponse | JSONResponse:
        if path is None:
            return JSONResponse({"detail": "the plotly package is not installed: "
                                           "pip install plotly"}, status_code=404)
        return FileResponse(path, media_type="text/javascript",
                            headers={"Cache-Control": "public, max-age=86400"})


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
    install_cors(app, settings)
    app.include_router(health.router)
    app.include_router(recordings.router)
    app.include_router(jobs.router)
    app.include_router(streams.router)
    app.include_router(live.router)
    app.include_router(auth.router)
    app.include_router(users.router)
    for resource in (berths, cameras, calibrations, vessels, sources, motions, exports, statistics):
        app.include_router(resource.router)
    app.include_router(alarms.router)
    app.include_router(webhooks.router)
    app.include_router(frames.router)
    app.include_router(analysis.router)
    app.include_router(ukc.router)
    _serve_vendor(app)
    static = frontend_dir()
    if static is not None:
        # Mounted last: API routes take precedence over files.
        app.mount("/", StaticFiles(directory=static, html=True), name="frontend")
    else:
        log.warning("frontend/ not found: only the API is served")
    return app
