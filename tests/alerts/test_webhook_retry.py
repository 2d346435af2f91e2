"""Back-off schedule (hand-computed), next attempts, and what each result leads to."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from vesselmotion.alerts import DEFAULT_RETRY_POLICY, RetryPolicy, WebhookError, decide, next_attempt
from vesselmotion.alerts.delivery import DeliveryResult

T0 = datetime(2026, 5, 9, 12, 0, 0, tzinfo=UTC)


def _result(code: int | None, kind: str = "response", error: str | None = None) -> DeliveryResult:
    return DeliveryResult(code, error, kind, 0.01)


def test_default_schedule_by_hand() -> None:
    # 30 s x 3^(n-1), capped at 7 h: 30, 90, 270, 810, 2430, 7290, 21870, 25200, 25200.
    assert DEFAULT_RETRY_POLICY.delays() == (30.0, 90.0, 270.0, 810.0, 2430.0, 7290.0, 21870.0,
                                             25200.0, 25200.0)
    total_h = sum(DEFAULT_RETRY_POLICY.delays()) / 3600
    assert total_h == pytest.approx(83190 / 3600)  # 23.1 h: "over about a day"


def test_next_attempt_times() -> None:
    assert next_attempt(1, T0) == T0 + timedelta(seconds=30)
    assert next_attempt(4, T0) == T0 + timedelta(seconds=810)
    assert next_attempt(9, T0) == T0 + timedelta(hours=7)
    assert next_attempt(10, T0) is None
    assert next_attempt(10_000, T0) is None
    with pytest.raises(WebhookError, match="start at 1"):
        next_attempt(0, T0)


def test_custom_policy_and_huge_attempt_numbers() -> None:
    policy = RetryPolicy(first_delay_s=1.0, factor=2.0, max_delay_s=10.0, max_attempts=10**9)
    assert [policy.delay_after(n) for n in (1, 2, 3, 4, 5, 6)] == [1.0, 2.0, 4.0, 8.0, 10.0, 10.0]
    assert policy.delay_after(10**8) == 10.0   # no overflow of 2 ** (10^8)
    flat = RetryPolicy(first_delay_s=60.0, factor=1.0, max_delay_s=60.0, max_attempts=3)
    assert flat.delays() == (60.0, 60.0)
    with pytest.raises(WebhookError, match="retry policy"):
        RetryPolicy(factor=0.5)
    assert RetryPolicy(max_attempts=1).delays() == ()


@pytest.mark.parametrize(("result", "attempt", "outcome", "delay_s"), [
    (_result(200), 1, "delivered", None),
    (_result(204), 10, "delivered", None),
    (_result(410), 1, "disabled", None),
    (_result(500), 1, "retry", 30.0),
    (_result(404), 3, "retry", 270.0),
    (_result(301), 2, "retry", 90.0),
    (_result(None, "network", "connection refused"), 2, "retry", 90.0),
    (_result(None, "timeout", "read timed out"), 9, "retry", 25200.0),
    (_result(500), 10, "failed", None),
    (_result(None, "refused", "127.0.0.1 is loopback"), 1, "failed", None),
])
def test_decide(result: DeliveryResult, attempt: int, outcome: str, delay_s: float | None) -> None:
    decision = decide(attempt, result, T0)
    assert decision.outcome == outcome
    expected = None if delay_s is None else T0 + timedelta(seconds=delay_s)
    assert decision.next_attempt_at == expected
    assert decision.reason
