"""``GET /api/v1/berths/{berth_id}/live``: a berth's live samples as Server-Sent Events.

First the berth's recent window (the last minute of samples, oldest first), then an event
``window_end`` (``{"n": N}``), then every update as it is published: events ``sample``
(``t`` capture time in POSIX seconds UTC, ``frame``, surge/sway/heave in m, roll/pitch/yaw
in deg, ``rms_px``, ``n_points``, ``status``; id ``<source_id>:<frame>``), ``gap`` (frames
that never arrived), ``health`` (a stream's figures, about once a second), ``alarm``
(an alarm transition or acknowledgement) and ``job`` (a recording job's progress after each
stored batch, when a Redis channel joins workers and API): ``live/messages.py``. A comment
line is sent every 15 s when nothing else is, so proxies keep the connection open.
"""

from __future__ import annotations

from collections.abc import AsyncIterable
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.sse import EventSourceResponse, ServerSentEvent

from ...db.repositories import berths
from ...db.session import session_scope
from ...live.channel import app_channel
from ...live.feed import live_feed
from ..access import ViewerDep

__all__ = ["router"]

router = APIRouter(prefix="/api/v1/berths", tags=["live"])


def _existing_berth(berth_id: int, request: Request) -> int:
    # Its own short session: a request's session would stay open as long as the stream.
    with session_scope(request.app.state.sessions) as session:
        if berths.get_berth(session, berth_id) is None:
            raise HTTPException(404, f"berth {berth_id} does not exist")
    return berth_id


@router.get("/{berth_id}/live", response_class=EventSourceResponse)
async def berth_live(principal: ViewerDep,  # first: no 404 to who may not ask
                     berth_id: Annotated[int, Depends(_existing_berth)],
                     request: Request) -> AsyncIterable[ServerSentEvent]:
    """The berth's recent window, then its live updates (see the module docstring)."""
    async for message in live_feed(app_channel(request.app), berth_id):
        kind = str(message.get("type", "message"))
        event_id = (f"{message['source_id']}:{message['frame']}" if kind == "sample" else None)
        yield ServerSentEvent(data=message, event=kind, id=event_id)
