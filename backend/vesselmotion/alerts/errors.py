"""Typed errors of webhook delivery."""

from __future__ import annotations

from ..errors import VesselMotionError

__all__ = ["WebhookError", "WebhookVerificationError", "UnsafeURLError"]


class WebhookError(VesselMotionError, ValueError):
    """A webhook secret, header or message is malformed; the message says what to fix."""


class WebhookVerificationError(WebhookError):
    """A received webhook is not authentic or not fresh (bad signature, stale timestamp)."""


class UnsafeURLError(WebhookError):
    """A webhook URL is refused by the SSRF guard (scheme, or an address that is not public)."""
