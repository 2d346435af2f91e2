"""The live channel: per-berth pub/sub (Redis or in-process) with a recent window."""

from .channel import (DEFAULT_WINDOW_S, InProcessChannel, LiveChannel, Subscription, app_channel,
                      channel_from_settings)
from .feed import WINDOW_END, live_feed
from .messages import gap_message, health_message, sample_message

__all__ = ["LiveChannel", "Subscription", "InProcessChannel", "channel_from_settings", "app_channel",
           "DEFAULT_WINDOW_S", "live_feed", "WINDOW_END", "sample_message", "gap_message",
           "health_message"]
