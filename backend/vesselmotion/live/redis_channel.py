"""The live channel over Redis: pub/sub for updates, a sorted set per berth for the window.

Keys (prefix ``vm:live:``): ``berth:<id>`` is the pub/sub channel; ``recent:<id>`` a sorted
set of the kept messages scored by their time (trimmed to the window on every publish,
and expiring when nothing is published for a while); ``state:<name>`` and
``lease:<name>`` plain keys with a time to live. A publish is one MULTI/EXEC round trip,
so a message is in the window exactly when it was sent to the subscribers.
"""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import redis
import redis.asyncio

from ..settings import redact_url
from .channel import DEFAULT_WINDOW_S, LiveChannel, Subscription, encode

__all__ = ["RedisChannel"]

_PREFIX = "vm:live:"
_TIMEOUTS = {"socket_connect_timeout": 5, "socket_timeout": 5}
# Take the lease if it is free or ours (then renew it); atomic inside Redis.
_ACQUIRE = """
local holder = redis.call('GET', KEYS[1])
if holder == false or holder == ARGV[1] then
  redis.call('SET', KEYS[1], ARGV[1], 'PX', ARGV[2])
  return 1
end
return 0
"""
_RELEASE = """
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
"""


class _RedisSubscription(Subscription):
    def __init__(self, pubsub: redis.asyncio.client.PubSub) -> None:
        self._pubsub = pubsub
        self.dropped = 0  # Redis itself disconnects a subscriber that falls too far behind

    async def get(self, timeout_s: float) -> dict[str, Any] | None:
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            message = await self._pubsub.get_message(ignore_subscribe_messages=True, timeout=left)
            if message is not None and message.get("type") == "message":
                return json.loads(message["data"])
        return None


class RedisChannel(LiveChannel):
    """See the module docstring; ``url`` is a redis:// or rediss:// URL."""

    def __init__(self, url: str, window_s: float = DEFAULT_WINDOW_S) -> None:
        super().__init__(window_s)
        self.url = url
        self._client = redis.Redis.from_url(url, decode_responses=True, **_TIMEOUTS)
        self._acquire = self._client.register_script(_ACQUIRE)
        self._release = self._client.register_script(_RELEASE)

    def __repr__(self) -> str:
        return f"RedisChannel({redact_url(self.url)!r})"

    def publish(self, berth_id: int, message: dict[str, Any], *, keep_t_s: float | None = None) -> None:
        text = encode(message)
        with self._client.pipeline(transaction=True) as pipe:
            if keep_t_s is not None:
                key = f"{_PREFIX}recent:{int(berth_id)}"
                pipe.zadd(key, {text: float(keep_t_s)})
                pipe.zremrangebyscore(key, "-inf", f"({keep_t_s - self.window_s}")
                pipe.expire(key, int(self.window_s * 2) + 10)
            pipe.publish(f"{_PREFIX}berth:{int(berth_id)}", text)
            pipe.execute()

    def recent(self, berth_id: int, now_s: float | None = None) -> list[dict[str, Any]]:
        since = (time.time() if now_s is None else now_s) - self.window_s
        texts = self._client.zrangebyscore(f"{_PREFIX}recent:{int(berth_id)}", since, "+inf")
        return [json.loads(t) for t in texts]

    @asynccontextmanager
    async def subscribe(self, berth_id: int) -> AsyncIterator[Subscription]:
        client = redis.asyncio.Redis.from_url(self.url, decode_responses=True, **_TIMEOUTS)
        pubsub = client.pubsub()
        try:
            await pubsub.subscribe(f"{_PREFIX}berth:{int(berth_id)}")
            # Wait for Redis to confirm: from then on no message is missed, so a window
            # read afterwards overlaps the live updates instead of leaving a hole.
            await pubsub.get_message(timeout=5)
            yield _RedisSubscription(pubsub)
        finally:
            await pubsub.aclose()
            await client.aclose()

    def put_state(self, name: str, value: dict[str, Any], ttl_s: float) -> None:
        self._client.set(f"{_PREFIX}state:{name}", encode(value), px=max(1, int(ttl_s * 1000)))

    def get_state(self, name: str) -> dict[str, Any] | None:
        text = self._client.get(f"{_PREFIX}state:{name}")
        return None if text is None else json.loads(text)

    def acquire_lease(self, name: str, owner: str, ttl_s: float) -> bool:
        key = f"{_PREFIX}lease:{name}"
        return bool(self._acquire(keys=[key], args=[owner, max(1, int(ttl_s * 1000))]))

    def release_lease(self, name: str, owner: str) -> None:
        self._release(keys=[f"{_PREFIX}lease:{name}"], args=[owner])

    def close(self) -> None:
        self._client.close()
