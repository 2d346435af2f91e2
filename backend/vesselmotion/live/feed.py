"""What a browser receives: the berth's recent window first, then the live updates.

The subscription is opened *before* the window is read, so nothing published in between
is lost; samples that arrive live but were already in the window (same source, frame not
newer) are skipped, so the client sees every sample once and in order per source.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Any

from .channel import LiveChannel
from .messages import sample_key

__all__ = ["live_feed", "WINDOW_END"]

#: The marker between the window and the live updates: ``{"type": "window_end", "n": N}``.
WINDOW_END = "window_end"


async def live_feed(channel: LiveChannel, berth_id: int,
                    poll_s: float = 1.0) -> AsyncIterator[dict[str, Any]]:
    """Messages of a berth: the recent window, a ``window_end`` marker, then live ones."""
    async with channel.subscribe(berth_id) as sub:
        window = await asyncio.to_thread(channel.recent, berth_id)
        newest: dict[int, int] = {}
        for message in window:
            key = sample_key(message)
            if key is not None:
                newest[key[0]] = max(newest.get(key[0], key[1]), key[1])
            yield message
        yield {"type": WINDOW_END, "n": len(window)}
        while True:
            message = await sub.get(poll_s)
            if message is None:
                continue
            key = sample_key(message)
            if key is not None and key[1] <= newest.get(key[0], -1):
                continue
            yield message
