"""The live channel: per-berth publish/subscribe with a recent window, plus small shared state.

Two implementations behind one interface, chosen by ``settings.redis_url``
(:func:`channel_from_settings`):

- :class:`InProcessChannel` (the embedded default): publisher threads and subscribers in
  the same process (the API server, which then also runs the streams);
- :class:`~vesselmotion.live.redis_channel.RedisChannel`: Redis pub/sub, so that streams
  measured in other processes (``vesselmotion streams run``) reach every API process.

Messages are JSON objects (NaN is refused: a missing value is ``null``). A message
published with ``keep_t_s`` (its time, POSIX seconds) also enters the berth's **recent
window**: the messages of the last ``window_s`` seconds, which a client that connects
mid-stream receives before the live updates (:func:`~vesselmotion.live.feed.live_feed`).

Besides messages the channel holds **state** (a JSON object per name with a time to live:
stream health, readable by any API process) and **leases** (who runs which stream: held by
one owner at a time, renewed while it runs, free again when it stops renewing).
"""

from __future__ import annotations

import asyncio
import collections
import json
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

__all__ = ["LiveChannel", "Subscription", "InProcessChannel", "channel_from_settings",
           "app_channel", "DEFAULT_WINDOW_S", "SUBSCRIBER_QUEUE"]

DEFAULT_WINDOW_S = 60.0
#: Messages a slow subscriber may fall behind by before its oldest are dropped (and counted).
SUBSCRIBER_QUEUE = 5000


def encode(message: dict[str, Any]) -> str:
    """The message as compact JSON; ValueError for NaN or infinity."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False)


class Subscription(ABC):
    """Messages of one berth, from the moment of subscribing."""

    dropped: int = 0

    @abstractmethod
    async def get(self, timeout_s: float) -> dict[str, Any] | None:
        """The next message, or None when none came within ``timeout_s``."""


class LiveChannel(ABC):
    """See the module docstring. Publishing and state are thread-safe and synchronous;
    subscribing is asynchronous (it serves the API's event loop)."""

    def __init__(self, window_s: float = DEFAULT_WINDOW_S) -> None:
        if not window_s > 0:
            raise ValueError(f"window_s must be > 0, got {window_s}")
        self.window_s = float(window_s)

    @abstractmethod
    def publish(self, berth_id: int, message: dict[str, Any], *, keep_t_s: float | None = None) -> None:
        """Send ``message`` to the berth's subscribers; keep it in the recent window at ``keep_t_s``."""

    @abstractmethod
    def recent(self, berth_id: int, now_s: float | None = None) -> list[dict[str, Any]]:
        """The kept messages with ``t >= now - window_s``, oldest first."""

    @abstractmethod
    def subscribe(self, berth_id: int):  # noqa: ANN201 - an async context manager
        """``async with channel.subscribe(berth) as sub`` -> :class:`Subscription`."""

    @abstractmethod
    def put_state(self, name: str, value: dict[str, Any], ttl_s: float) -> None:
        """Store ``value`` under ``name`` for ``ttl_s`` seconds."""

    @abstractmethod
    def get_state(self, name: str) -> dict[str, Any] | None:
        """The stored value, or None (never stored or expired)."""

    @abstractmethod
    def acquire_lease(self, name: str, owner: str, ttl_s: float) -> bool:
        """Take or renew the lease ``name`` for ``ttl_s`` seconds; False when another holds it."""

    @abstractmethod
    def release_lease(self, name: str, owner: str) -> None:
        """Give the lease up (nothing happens unless ``owner`` holds it)."""

    def close(self) -> None:
        """Release connections (idempotent)."""


class _LocalSubscription(Subscription):
    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self._queue: asyncio.Queue[str] = asyncio.Queue()
        self.dropped = 0

    def deliver(self, text: str) -> None:
        """Called in the subscriber's loop (through call_soon_threadsafe)."""
        if self._queue.qsize() >= SUBSCRIBER_QUEUE:
            self._queue.get_nowait()
            self.dropped += 1
        self._queue.put_nowait(text)

    async def get(self, timeout_s: float) -> dict[str, Any] | None:
        try:
            return json.loads(await asyncio.wait_for(self._queue.get(), timeout_s))
        except (asyncio.TimeoutError, TimeoutError):
            return None


class InProcessChannel(LiveChannel):
    """The channel within one process (see the module docstring)."""

    def __init__(self, window_s: float = DEFAULT_WINDOW_S) -> None:
        super().__init__(window_s)
        self._lock = threading.Lock()
        self._recent: dict[int, collections.deque[tuple[float, str]]] = {}
        self._subscribers: dict[int, set[_LocalSubscription]] = {}
        self._state: dict[str, tuple[float, str]] = {}
        self._leases: dict[str, tuple[str, float]] = {}

    def publish(self, berth_id: int, message: dict[str, Any], *, keep_t_s: float | None = None) -> None:
        text = encode(message)
        with self._lock:
            if keep_t_s is not None:
                window = self._recent.setdefault(int(berth_id), collections.deque())
                window.append((float(keep_t_s), text))
                while window and window[0][0] < keep_t_s - self.window_s:
                    window.popleft()
            subscribers = list(self._subscribers.get(int(berth_id), ()))
        for sub in subscribers:
            try:
                sub.loop.call_soon_threadsafe(sub.deliver, text)
            except RuntimeError:  # its event loop is closed: the client is gone
                self._unsubscribe(int(berth_id), sub)

    def recent(self, berth_id: int, now_s: float | None = None) -> list[dict[str, Any]]:
        since = (time.time() if now_s is None else now_s) - self.window_s
        with self._lock:
            kept = list(self._recent.get(int(berth_id), ()))
        return [json.loads(text) for t, text in kept if t >= since]

    @asynccontextmanager
    async def subscribe(self, berth_id: int) -> AsyncIterator[Subscription]:
        sub = _LocalSubscription(asyncio.get_running_loop())
        with self._lock:
            self._subscribers.setdefault(int(berth_id), set()).add(sub)
        try:
            yield sub
        finally:
            self._unsubscribe(int(berth_id), sub)

    def _unsubscribe(self, berth_id: int, sub: _LocalSubscription) -> None:
        with self._lock:
            self._subscribers.get(berth_id, set()).discard(sub)

    def put_state(self, name: str, value: dict[str, Any], ttl_s: float) -> None:
        with self._lock:
            self._state[name] = (time.monotonic() + ttl_s, encode(value))

    def get_state(self, name: str) -> dict[str, Any] | None:
        with self._lock:
            expires, text = self._state.get(name, (0.0, ""))
        return json.loads(text) if expires > time.monotonic() else None

    def acquire_lease(self, name: str, owner: str, ttl_s: float) -> bool:
        now = time.monotonic()
        with self._lock:
            holder, expires = self._leases.get(name, ("", 0.0))
            if holder not in ("", owner) and expires > now:
                return False
            self._leases[name] = (owner, now + ttl_s)
            return True

    def release_lease(self, name: str, owner: str) -> None:
        with self._lock:
            if self._leases.get(name, ("", 0.0))[0] == owner:
                del self._leases[name]


def channel_from_settings(settings: Any, window_s: float = DEFAULT_WINDOW_S) -> LiveChannel:
    """Redis pub/sub when ``settings.redis_url`` is set, else the in-process channel."""
    if settings.redis_url:
        from .redis_channel import RedisChannel

        return RedisChannel(settings.redis_url, window_s)
    return InProcessChannel(window_s)


def app_channel(app: Any) -> LiveChannel:
    """The channel of an application (made from ``app.state.settings`` on first use)."""
    with _APP_LOCK:
        channel = getattr(app.state, "live_channel", None)
        if channel is None:
            channel = channel_from_settings(app.state.settings)
            app.state.live_channel = channel
        return channel


_APP_LOCK = threading.Lock()
