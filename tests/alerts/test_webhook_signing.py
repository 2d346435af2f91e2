"""Standard Webhooks signatures against the published test vectors; verification rules."""

from __future__ import annotations

import base64

import pytest

from vesselmotion.alerts import WebhookError, WebhookVerificationError, generate_secret, sign, verify
from vesselmotion.alerts.signing import secret_key, signature_headers

# Published examples (Standard Webhooks specification repository; Svix documentation).
VECTORS = [
    ("whsec_MfKQ9r8GKYqrTwjUPD8ILPZIo2LaLaSw", "msg_p5jXN8AQM9LWM0D4loKWxJek", 1614265330,
     b'{"test": 2432232314}', "v1,g0hM9SsE+OTPJTGt/tmIKtSyZlE3uFJELVlNIOLJ1OE="),
    ("whsec_plJ3nmyCDGBKInavdOK15jsl", "msg_loFOjxBNrRLzqYUf", 1731705121,
     b'{"event_type":"ping","data":{"success":true}}',
     "v1,rAvfW3dJ/X/qxhsaXPOyyCGmRKsaKWcsNccKXlIktD0="),
]
SECRET, MSG_ID, STAMP, BODY, SIGNATURE = VECTORS[0]


@pytest.mark.parametrize(("secret", "msg_id", "stamp", "body", "expected"), VECTORS)
def test_published_vectors(secret: str, msg_id: str, stamp: int, body: bytes, expected: str) -> None:
    assert sign(secret, msg_id, stamp, body) == expected
    headers = {"webhook-id": msg_id, "webhook-timestamp": str(stamp), "webhook-signature": expected}
    assert verify(secret, headers, body, now_s=stamp + 10) == msg_id


def _headers(**changes: str) -> dict[str, str]:
    return {"webhook-id": MSG_ID, "webhook-timestamp": str(STAMP), "webhook-signature": SIGNATURE,
            **changes}


@pytest.mark.parametrize("offset_s", [-300, 0, 300])
def test_five_minutes_of_tolerance_either_way(offset_s: int) -> None:
    assert verify(SECRET, _headers(), BODY, now_s=STAMP + offset_s) == MSG_ID


@pytest.mark.parametrize("offset_s", [-301, 301, 86400])
def test_stale_or_future_timestamps_are_rejected(offset_s: int) -> None:
    with pytest.raises(WebhookVerificationError, match="stale or replayed"):
        verify(SECRET, _headers(), BODY, now_s=STAMP + offset_s)


@pytest.mark.parametrize(("headers", "body"), [
    (_headers(), b'{"test": 2432232315}'),
    (_headers(**{"webhook-id": "msg_p5jXN8AQM9LWM0D4loKWxJeK"}), BODY),
    (_headers(**{"webhook-timestamp": str(STAMP + 1)}), BODY),
    (_headers(**{"webhook-signature": "v2," + SIGNATURE[3:]}), BODY),
    (_headers(**{"webhook-signature": SIGNATURE[3:]}), BODY),
], ids=["body", "id", "timestamp", "other-version", "no-version"])
def test_tampering_is_detected(headers: dict[str, str], body: bytes) -> None:
    with pytest.raises(WebhookVerificationError, match="no webhook-signature matches"):
        verify(SECRET, headers, body, now_s=STAMP)


def test_any_of_several_signatures_and_secrets_matches() -> None:
    other = generate_secret()
    rotated = _headers(**{"webhook-signature": f"v1,bm90IGl0 {SIGNATURE}"})
    assert verify(SECRET, rotated, BODY, now_s=STAMP) == MSG_ID
    assert verify([other, SECRET], _headers(), BODY, now_s=STAMP) == MSG_ID
    both = signature_headers([other, SECRET], MSG_ID, STAMP, BODY)
    assert both["webhook-signature"] == f"{sign(other, MSG_ID, STAMP, BODY)} {SIGNATURE}"
    with pytest.raises(WebhookVerificationError):
        verify(other[:-4] + "AAA=", _headers(), BODY, now_s=STAMP)


def test_header_names_in_any_case_and_missing_ones() -> None:
    upper = {k.upper(): v for k, v in _headers().items()}
    assert verify(SECRET, upper, BODY, now_s=STAMP) == MSG_ID
    for name in ("webhook-id", "webhook-timestamp", "webhook-signature"):
        partial = {k: v for k, v in _headers().items() if k != name}
        with pytest.raises(WebhookVerificationError, match=f"missing header {name}"):
            verify(SECRET, partial, BODY, now_s=STAMP)
    with pytest.raises(WebhookVerificationError, match="integer Unix seconds"):
        verify(SECRET, _headers(**{"webhook-timestamp": "2021-02-25T15:02:10Z"}), BODY, now_s=STAMP)
    with pytest.raises(WebhookVerificationError, match="webhook-id"):
        verify(SECRET, _headers(**{"webhook-id": ""}), BODY, now_s=STAMP)


def test_generated_secrets() -> None:
    secret = generate_secret()
    assert secret.startswith("whsec_") and len(base64.b64decode(secret[6:])) == 32
    assert generate_secret() != secret
    with pytest.raises(WebhookError, match="24-64 bytes"):
        generate_secret(8)


@pytest.mark.parametrize("bad", ["whsec_not base64!", "whsec_", "whsec_c2hvcnQ="])
def test_malformed_secrets(bad: str) -> None:
    with pytest.raises(WebhookError, match="webhook secret"):
        secret_key(bad)


def test_prefix_is_optional_and_signing_needs_secrets() -> None:
    assert sign(SECRET[len("whsec_"):], MSG_ID, STAMP, BODY) == SIGNATURE
    with pytest.raises(WebhookError, match="non-empty sequence"):
        signature_headers(SECRET, MSG_ID, STAMP, BODY)
    with pytest.raises(WebhookError, match="non-empty sequence"):
        signature_headers([], MSG_ID, STAMP, BODY)
