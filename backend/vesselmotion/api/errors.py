"""Errors as JSON bodies with the same words as the typed errors; never a stack trace."""

from __future__ import annotations

import logging
import uuid

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError, IntegrityError

from ..errors import FormatError, VesselMotionError

__all__ = ["install_error_handlers"]

log = logging.getLogger(__name__)


async def _typed_error(_request: Request, err: Exception) -> JSONResponse:
    status = 422 if isinstance(err, FormatError) else 400
    return JSONResponse({"detail": str(err)}, status_code=status)


async def _conflict(request: Request, err: Exception) -> JSONResponse:
    # The constraint's SQL stays in the server log; routers check the usual conflicts
    # first and answer them in words, this is the backstop for races between requests.
    log.info("integrity error on %s %s: %s", request.method, request.url.path, err)
    return JSONResponse({"detail": "the change conflicts with stored data (a name already "
                                   "in use, or rows that still refer to it); reload and retry"},
                        status_code=409)


def _raised_in_database(err: BaseException) -> bool:
    tb = err.__traceback__
    while tb is not None:
        if "sqlalchemy" in tb.tb_frame.f_code.co_filename:
            return True
        tb = tb.tb_next
    return False


async def _out_of_range(request: Request, err: Exception) -> JSONResponse:
    # A number past what the database stores (SQLite raises OverflowError binding it,
    # PostgreSQL a DataError): the request names nothing that can exist. An overflow
    # elsewhere is a bug of ours and answered as one.
    if isinstance(err, OverflowError) and not _raised_in_database(err):
        return await _unexpected(request, err)
    log.info("value out of range on %s %s: %s", request.method, request.url.path, err)
    return JSONResponse({"detail": "a number in the request is out of range for the database "
                                   "(ids are at most 2147483647)"}, status_code=422)


async def _unexpected(request: Request, err: Exception) -> JSONResponse:
    error_id = uuid.uuid4().hex[:12]
    # The traceback goes to the server log only; the client gets an id to quote.
    log.error("unhandled error %s on %s %s", error_id, request.method, request.url.path,
              exc_info=err)
    return JSONResponse({"detail": f"internal error (id {error_id}); see the server log"},
                        status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    """Typed errors -> 400/422 with their message; a database constraint -> 409; a number
    out of the database's range -> 422; anything else -> 500 with an id."""
    app.add_exception_handler(VesselMotionError, _typed_error)
    app.add_exception_handler(IntegrityError, _conflict)
    app.add_exception_handler(DataError, _out_of_range)
    app.add_exception_handler(OverflowError, _out_of_range)
    app.add_exception_handler(Exception, _unexpected)
