"""``GET /api/health``: the state of the database and of the task queue."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from ... import __version__
from ...db.migrate import schema_status
from ...workers.health import OK, queue_status

router = APIRouter(prefix="/api", tags=["health"])


@router.get("/health")
def health(request: Request) -> JSONResponse:
    """``{"database", "queue", "version"}``; 200 when both are "ok", else 503.

    "queue" is "ok" only when a worker really answered a ping task; otherwise it says why
    ("broker unreachable (...)", "no worker answered a ping within 2 s", ...).
    """
    state = request.app.state
    body = {
        "database": schema_status(state.engine, state.schema_head),
        "queue": queue_status(state.celery, state.settings.worker_ping_timeout_s),
        "version": __version__,
    }
    healthy = body["database"] == OK and body["queue"] == OK
    return JSONResponse(body, status_code=200 if healthy else 503)
