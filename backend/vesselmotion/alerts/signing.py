"""Standard Webhooks signatures (https://www.standardwebhooks.com/), symmetric ``v1``.

A message is sent with three headers:

- ``webhook-id``: the message id, the same on every retry (receivers deduplicate on it);
- ``webhook-timestamp``: integer Unix seconds of this attempt;
- ``webhook-signature``: ``v1,<base64 HMAC-SHA256 of "id.timestamp.body">``; several
  space-separated signatures while a secret is rotated (one per active secret).

A secret is ``whsec_<base64 of 24-64 random bytes>``; the HMAC key is the decoded bytes.
A receiver accepts a message when any ``v1`` signature matches and the timestamp is
within 5 minutes of its clock (either way), which bounds replays.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import hmac
import secrets as _random
import time
from collections.abc import Mapping, Sequence

from .errors import WebhookError, WebhookVerificationError

__all__ = ["SECRET_PREFIX", "TOLERANCE_S", "generate_secret", "secret_key", "sign",
           "signature_headers", "verify"]

SECRET_PREFIX = "whsec_"
TOLERANCE_S = 300
_MIN_KEY_BYTES = 24
_MAX_KEY_BYTES = 64


def generate_secret(n_bytes: int = 32) -> str:
    """A new random secret ``whsec_<base64>`` of ``n_bytes`` (24-64) key bytes."""
    if not _MIN_KEY_BYTES <= n_bytes <= _MAX_KEY_BYTES:
        raise WebhookError(f"a webhook key has {_MIN_KEY_BYTES}-{_MAX_KEY_BYTES} bytes, "
                           f"asked for {n_bytes}")
    return SECRET_PREFIX + base64.b64encode(_random.token_bytes(n_bytes)).decode("ascii")


def secret_key(secret: str) -> bytes:
    """The HMAC key of ``whsec_<base64>`` (the prefix is optional, as in the reference code).

    Raises
    ------
    WebhookError
        When the rest is not base64 or decodes to fewer than 16 bytes.
    """
    text = secret[len(SECRET_PREFIX):] if secret.startswith(SECRET_PREFIX) else secret
    try:
        key = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise WebhookError("a webhook secret must be 'whsec_' followed by base64 "
                           "(generate one with generate_secret())") from None
    if len(key) < 16:
        raise WebhookError(f"a webhook secret must hold at least 16 key bytes, this one has {len(key)}")
    return key


def _signed_content(msg_id: str, timestamp: int, body: bytes) -> bytes:
    if not msg_id or any(c.isspace() for c in msg_id):
        raise WebhookError(f"a webhook id must be non-empty without spaces, got {msg_id!r}")
    return msg_id.encode("utf-8") + b"." + str(int(timestamp)).encode("ascii") + b"." + body


def sign(secret: str, msg_id: str, timestamp: int, body: bytes) -> str:
    """``v1,<base64 HMAC-SHA256(key, "id.timestamp.body")>`` of one message.

    Parameters
    ----------
    secret : str
        ``whsec_<base64>``.
    msg_id : str
        The ``webhook-id``.
    timestamp : int
        The ``webhook-timestamp``, Unix seconds.
    body : bytes
        The exact request body.
    """
    digest = hmac.new(secret_key(secret), _signed_content(msg_id, timestamp, body),
                      hashlib.sha256).digest()
    return "v1," + base64.b64encode(digest).decode("ascii")


def signature_headers(secrets: Sequence[str], msg_id: str, timestamp: int,
                      body: bytes) -> dict[str, str]:
    """The three Standard Webhooks headers, signed with every active secret (rotation)."""
    if isinstance(secrets, str) or not secrets:
        raise WebhookError("sign with a non-empty sequence of secrets (old and new while rotating)")
    return {"webhook-id": msg_id, "webhook-timestamp": str(int(timestamp)),
            "webhook-signature": " ".join(sign(s, msg_id, timestamp, body) for s in secrets)}


def _header(headers: Mapping[str, str], name: str) -> str:
    for key, value in headers.items():
        if key.lower() == name:
            return value
    raise WebhookVerificationError(f"missing header {name}")


def verify(secrets: str | Sequence[str], headers: Mapping[str, str], body: bytes,
           now_s: float | None = None, tolerance_s: float = TOLERANCE_S) -> str:
    """Check a received message; return its ``webhook-id``.

    Parameters
    ----------
    secrets : str or sequence of str
        The receiver's secret(s); any may match (rotation on the receiver's side).
    headers : Mapping[str, str]
        The request headers (names in any case).
    body : bytes
        The raw request body, exactly as received.
    now_s : float, optional
        The receiver's clock, Unix seconds (default: now).
    tolerance_s : float
        Largest accepted distance between the timestamp and ``now_s`` (300 s).

    Raises
    ------
    WebhookVerificationError
        Missing headers, a timestamp that is not an integer or too old / too new, or no
        ``v1`` signature that matches.
    """
    msg_id = _header(headers, "webhook-id").strip()
    if not msg_id or any(c.isspace() for c in msg_id):
        raise WebhookVerificationError(f"webhook-id must be non-empty without spaces, got {msg_id!r}")
    stamp = _header(headers, "webhook-timestamp").strip()
    if not stamp.isdigit():
        raise WebhookVerificationError(f"webhook-timestamp must be integer Unix seconds, got {stamp!r}")
    now = time.time() if now_s is None else float(now_s)
    if abs(now - int(stamp)) > tolerance_s:
        raise WebhookVerificationError(f"webhook-timestamp {stamp} is more than {tolerance_s:g} s "
                                       f"from now ({now:.0f}): stale or replayed message")
    keys = [secrets] if isinstance(secrets, str) else list(secrets)
    expected = [sign(k, msg_id, int(stamp), body).encode("ascii") for k in keys]
    for candidate in _header(headers, "webhook-signature").split():
        if candidate.startswith("v1,") and any(
                hmac.compare_digest(candidate.encode("ascii", "replace"), e) for e in expected):
            return msg_id
    raise WebhookVerificationError("no webhook-signature matches: wrong secret or altered message")
