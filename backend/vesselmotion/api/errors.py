"""Errors as JSON bodies with the same words as the typed errors; never a stack trace."""

from __future__ import annotations

import logging
import uuid

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from ..errors import FormatError, VesselMotionError

__all__ = ["install_error_handlers"]

log = logging.getLogger(__name__)


async def _typed_error(_request: Request, err: Exception) -> JSONResponse:
    status = 422 if isinstance(err, FormatError) else 400
    return JSONResponse({"detail": str(err)}, status_code=status)


async def _unexpected(request: Request, err: Exception) -> JSONResponse:
    error_id = uuid.uuid4().hex[:12]
    # The traceback goes to the server log only; the client gets an id to quote.
    log.error("unhandled error %s on %s %s", error_id, request.method, request.url.path,
              exc_info=err)
    return JSONResponse({"detail": f"internal error (id {error_id}); see the server log"},
                        status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    """Typed errors -> 400/422 with their message; anything else -> 500 with an id."""
    app.add_exception_handler(VesselMotionError, _typed_error)
    app.add_exception_handler(Exception, _unexpected)
