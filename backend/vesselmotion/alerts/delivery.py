"""One delivery attempt of a signed webhook (no database, no queue: the task layer calls it).

``deliver`` checks the URL with the SSRF guard, signs the body with the attempt's
timestamp and the message's fixed ``webhook-id``, POSTs it to the checked address (never
re-resolving the name), follows no redirect, ignores proxy variables, and returns what
happened: a status code, or the error. It never raises for a receiver's failure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import httpx

from .errors import UnsafeURLError
from .signing import signature_headers
from .ssrf import AllowList, Resolver, ResolvedURL, check_url, is_address, pinned_url

__all__ = ["USER_AGENT", "Endpoint", "WebhookMessage", "DeliveryOptions", "DeliveryResult",
           "deliver"]

USER_AGENT = "VesselMotion-Webhooks/1"


@dataclass(frozen=True)
class Endpoint:
    """Where a subscription's messages go.

    Attributes
    ----------
    url : str
        http(s) URL of the receiver.
    secrets : tuple of str
        Active signing secrets ``whsec_...``: one, or the old and the new while rotating.
    """

    url: str
    secrets: tuple[str, ...]


@dataclass(frozen=True)
class WebhookMessage:
    """A message: its ``webhook-id`` (stable across retries) and its exact body."""

    msg_id: str
    body: bytes


@dataclass(frozen=True)
class DeliveryOptions:
    """How an attempt is made.

    Attributes
    ----------
    allow : AllowList
        The admin's SSRF exceptions.
    connect_timeout_s : float
        Limit on connecting (TCP and TLS), seconds.
    timeout_s : float
        Limit on each read, write and wait for a connection, seconds.
    resolver : Resolver or None
        Name resolution; None = the system's.
    excerpt_bytes : int
        How much of the response body to keep for the delivery log.
    """

    allow: AllowList = field(default_factory=AllowList)
    connect_timeout_s: float = 5.0
    timeout_s: float = 15.0
    resolver: Resolver | None = None
    excerpt_bytes: int = 1024


@dataclass(frozen=True)
class DeliveryResult:
    """What one attempt came to.

    Attributes
    ----------
    status_code : int or None
        The receiver's HTTP status; None when no response arrived.
    error : str or None
        Why there was no (successful) response: the network error, timeout or refusal.
    kind : str
        ``response`` (a status arrived), ``network``, ``timeout`` or ``refused`` (SSRF
        guard: no request was sent).
    duration_s : float
        Wall time of the attempt.
    response_excerpt : str
        The start of the response body (UTF-8, undecodable bytes replaced).
    """

    status_code: int | None
    error: str | None
    kind: str
    duration_s: float
    response_excerpt: str = ""

    @property
    def ok(self) -> bool:
        """True for a 2xx response: the receiver has the message."""
        return self.status_code is not None and 200 <= self.status_code < 300


def _host_header(target: ResolvedURL) -> str:
    host = f"[{target.host}]" if ":" in target.host else target.host
    default = {"http": 80, "https": 443}[target.scheme]
    return host if target.port == default else f"{host}:{target.port}"


def _post(target: ResolvedURL, message: WebhookMessage, headers: dict[str, str],
          options: DeliveryOptions) -> tuple[int, str]:
    extensions = {}
    if target.scheme == "https" and not is_address(target.host):
        # TLS is negotiated and verified for the name, though we connect to its address.
        extensions["sni_hostname"] = target.host
    timeout = httpx.Timeout(options.timeout_s, connect=options.connect_timeout_s)
    with httpx.Client(timeout=timeout, follow_redirects=False, trust_env=False) as client:
        with client.stream("POST", pinned_url(target, target.addresses[0]), content=message.body,
                           headers=headers, extensions=extensions) as response:
            excerpt = b""
            for chunk in response.iter_bytes():
                excerpt += chunk
                if len(excerpt) >= options.excerpt_bytes:
                    break
            return response.status_code, excerpt[:options.excerpt_bytes].decode("utf-8", "replace")


def deliver(endpoint: Endpoint, message: WebhookMessage, options: DeliveryOptions | None = None,
            now_s: float | None = None) -> DeliveryResult:
    """Make one attempt to deliver ``message`` to ``endpoint``.

    Parameters
    ----------
    endpoint : Endpoint
        URL and signing secrets.
    message : WebhookMessage
        ``webhook-id`` and body; the same on every attempt.
    options : DeliveryOptions, optional
        Allow-list, timeouts, resolver.
    now_s : float, optional
        The attempt's ``webhook-timestamp``, Unix seconds (default: now).

    Returns
    -------
    DeliveryResult
        Status code or error; see ``retry.decide`` for what to do next.
    """
    options = options or DeliveryOptions()
    started = time.monotonic()

    def result(code: int | None, error: str | None, kind: str, excerpt: str = "") -> DeliveryResult:
        return DeliveryResult(code, error, kind, time.monotonic() - started, excerpt)

    try:
        target = check_url(endpoint.url, options.allow, options.resolver)
    except UnsafeURLError as err:
        return result(None, str(err), "refused")
    except OSError as err:
        return result(None, f"cannot resolve the receiver's host: {err}", "network")
    stamp = int(time.time() if now_s is None else now_s)
    headers = signature_headers(endpoint.secrets, message.msg_id, stamp, message.body)
    headers.update({"content-type": "application/json", "user-agent": USER_AGENT,
                    "host": _host_header(target)})
    try:
        code, excerpt = _post(target, message, headers, options)
    except httpx.TimeoutException as err:
        return result(None, f"timed out ({type(err).__name__}): {err}", "timeout")
    except httpx.HTTPError as err:
        return result(None, f"{type(err).__name__}: {err}", "network")
    error = None if 200 <= code < 300 else f"receiver answered HTTP {code}"
    return result(code, error, "response", excerpt)
