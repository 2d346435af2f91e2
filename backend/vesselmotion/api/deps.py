"""Request dependencies (``Annotated`` aliases used by the routers).

The session commits when the request's handler returns and rolls back when it raises:
the request is the unit of work.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from ..db.session import session_scope
from ..settings import Settings

__all__ = ["SettingsDep", "SessionDep", "get_settings", "get_session"]


def get_settings(request: Request) -> Settings:
    """The settings the app was created with."""
    return request.app.state.settings


def get_session(request: Request) -> Iterator[Session]:
    """A session for this request, committed at its end."""
    with session_scope(request.app.state.sessions) as session:
        yield session


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session)]
