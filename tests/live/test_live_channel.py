"""The live channel, in-process and over the real Redis (db 15): window, pub/sub, state, leases."""

from __future__ import annotations

import asyncio
import threading
import time

import pytest

from vesselmotion.ingest.stream_parts import Gap
from vesselmotion.live import (InProcessChannel, channel_from_settings, gap_message, live_feed,
                               sample_message)
from vesselmotion.live.feed import WINDOW_END


@pytest.fixture(params=["in-process", pytest.param("redis", marks=pytest.mark.redis)])
def channel(request):
    if request.param == "in-process":
        made = InProcessChannel(window_s=10.0)
    else:
        from vesselmotion.live.redis_channel import RedisChannel

        made = RedisChannel(request.getfixturevalue("redis_test_url"), window_s=10.0)
    yield made
    made.close()


def _row(frame: int, t: float, heave: float | None = 0.01):
    motions = (None,) * 6 if heave is None else (0.0, 0.0, heave, 0.0, 0.0, 0.0)
    return (frame, t, *motions, None if heave is None else 0.2, 0 if heave is None else 8,
            "ok" if heave is not None else "lost")


def test_sample_messages_carry_the_row_and_gap_messages_the_gap():
    msg = sample_message(3, 1, _row(7, 1000.5))
    assert msg == {"type": "sample", "source_id": 3, "berth_id": 1, "frame": 7, "t": 1000.5,
                   "surge": 0.0, "sway": 0.0, "heave": 0.01, "roll": 0.0, "pitch": 0.0, "yaw": 0.0,
                   "rms_px": 0.2, "n_points": 8, "status": "ok"}
    lost = sample_message(3, 1, _row(8, 1000.54, None))
    assert lost["heave"] is None and lost["status"] == "lost"
    assert gap_message(3, 1, Gap(9, 74, 1000.54, 1003.54))["n_frames"] == 74


def test_the_recent_window_keeps_the_last_window_s_of_kept_messages(channel):
    now = time.time()
    assert channel.recent(1) == []  # nothing published yet
    for k in range(30):  # one per second, the last at `now`
        channel.publish(1, sample_message(5, 1, _row(k, now - 29 + k)), keep_t_s=now - 29 + k)
    channel.publish(1, {"type": "health", "source_id": 5})  # not kept
    frames = [m["frame"] for m in channel.recent(1, now_s=now)]
    assert frames == list(range(19, 30))  # t >= now - 10 s: 11 samples, oldest first
    assert [m["frame"] for m in channel.recent(1, now_s=now + 5)] == list(range(24, 30))
    assert channel.recent(2, now_s=now) == []  # another berth


def test_nan_is_refused_null_is_the_missing_value(channel):
    with pytest.raises(ValueError):
        channel.publish(1, {"type": "sample", "heave": float("nan")})


def test_state_expires_after_its_time_to_live(channel):
    assert channel.get_state("stream:1:health") is None
    channel.put_state("stream:1:health", {"state": "streaming", "fps_in": 25.0}, ttl_s=0.3)
    assert channel.get_state("stream:1:health") == {"state": "streaming", "fps_in": 25.0}
    time.sleep(0.45)
    assert channel.get_state("stream:1:health") is None


def test_a_lease_has_one_holder_until_released_or_expired(channel):
    assert channel.acquire_lease("stream:9", "a", ttl_s=0.4)
    assert not channel.acquire_lease("stream:9", "b", ttl_s=0.4)
    assert channel.acquire_lease("stream:9", "a", ttl_s=0.4)  # renewal
    channel.release_lease("stream:9", "b")  # not b's: nothing happens
    assert not channel.acquire_lease("stream:9", "b", ttl_s=0.4)
    channel.release_lease("stream:9", "a")
    assert channel.acquire_lease("stream:9", "b", ttl_s=0.4)
    time.sleep(0.55)  # b stopped renewing
    assert channel.acquire_lease("stream:9", "a", ttl_s=0.4)


def test_subscribers_get_what_is_published_from_another_thread_in_order(channel):
    async def scenario():
        async with channel.subscribe(4) as sub:
            assert await sub.get(0.05) is None  # nothing yet
            publisher = threading.Thread(target=lambda: [
                channel.publish(4, {"type": "sample", "source_id": 1, "frame": k}) for k in range(50)])
            publisher.start()
            got = [await sub.get(2.0) for _ in range(50)]
            publisher.join()
            return got, await sub.get(0.05)

    got, extra = asyncio.run(scenario())
    assert [m["frame"] for m in got] == list(range(50)) and extra is None


def test_a_client_gets_the_window_first_then_live_samples_once_each(channel):
    now = time.time()
    for k in range(5):
        channel.publish(2, sample_message(7, 2, _row(k, now - 1 + 0.1 * k)), keep_t_s=now - 1 + 0.1 * k)

    async def scenario():
        feed = live_feed(channel, 2, poll_s=0.1)
        window = [await anext(feed) for _ in range(6)]
        # Frame 4 again (as if published between subscribing and reading the window),
        # then new frames 5 and 6 and a gap.
        for k in (4, 5, 6):
            channel.publish(2, sample_message(7, 2, _row(k, now)), keep_t_s=now)
        channel.publish(2, gap_message(7, 2, Gap(7, 3, now, now + 0.16)))
        live = [await asyncio.wait_for(anext(feed), 3.0) for _ in range(3)]
        await feed.aclose()
        return window, live

    window, live = asyncio.run(scenario())
    assert [m.get("frame") for m in window[:5]] == [0, 1, 2, 3, 4]
    assert window[5] == {"type": WINDOW_END, "n": 5}
    assert [(m["type"], m.get("frame")) for m in live] == [("sample", 5), ("sample", 6), ("gap", None)]


def test_the_settings_choose_the_implementation(tmp_path, redis_test_url):
    from vesselmotion.live.redis_channel import RedisChannel
    from vesselmotion.settings import load_settings

    embedded = load_settings(env_file=None, data_dir=tmp_path)
    assert isinstance(channel_from_settings(embedded), InProcessChannel)
    with_redis = load_settings(env_file=None, data_dir=tmp_path, redis_url=redis_test_url)
    made = channel_from_settings(with_redis)
    assert isinstance(made, RedisChannel)
    made.close()
