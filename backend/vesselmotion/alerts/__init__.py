"""Webhook delivery: payloads, Standard Webhooks signatures, the SSRF guard, retries.

- ``payload``: the documented JSON of each event, event types, stable event and message ids.
- ``signing``: ``webhook-id`` / ``webhook-timestamp`` / ``webhook-signature`` (v1 HMAC-SHA256),
  secrets ``whsec_...``, verification with 5 minutes of tolerance.
- ``ssrf``: only http(s) to public addresses (checked after DNS) unless allow-listed.
- ``delivery``: one attempt (``deliver``) with timeouts, returning the status or the error.
- ``retry``: the exponential back-off schedule over about a day and what each result means.

Uses the standard library and httpx only; the Celery task, the delivery log (database)
and the API endpoints are thin layers over these functions.
"""

from .delivery import DeliveryOptions, DeliveryResult, Endpoint, WebhookMessage, deliver
from .errors import UnsafeURLError, WebhookError, WebhookVerificationError
from .payload import (EVENT_TYPES, AlarmContext, acknowledgement_payload, alarm_payload,
                      encode_body, message_id, ping_payload, transition_event_id)
from .retry import DEFAULT_RETRY_POLICY, DeliveryDecision, RetryPolicy, decide, next_attempt
from .signing import generate_secret, sign, signature_headers, verify
from .ssrf import AllowList, check_url

__all__ = ["DeliveryOptions", "DeliveryResult", "Endpoint", "WebhookMessage", "deliver",
           "UnsafeURLError", "WebhookError", "WebhookVerificationError", "EVENT_TYPES",
           "AlarmContext", "acknowledgement_payload", "alarm_payload", "encode_body",
           "message_id", "ping_payload", "transition_event_id", "DEFAULT_RETRY_POLICY",
           "DeliveryDecision", "RetryPolicy", "decide", "next_attempt", "generate_secret",
           "sign", "signature_headers", "verify", "AllowList", "check_url"]
