"""When to try a webhook again, and what an attempt's result means for the subscription.

The default schedule is exponential: after failed attempt n (1-based) the next one waits
``min(30 s * 3**(n - 1), 7 h)``, for 10 attempts in all:

    30 s, 90 s, 4.5 min, 13.5 min, 40.5 min, 2.0 h, 6.1 h, 7 h, 7 h

so the last attempt comes about 23.1 h after the first ("over about a day"). There is no
random jitter: the schedule is the same in the delivery log, the tests and the docs.

Outcomes (:func:`decide`): a 2xx response is ``delivered``; 410 Gone means the receiver is
gone for good: ``disabled`` (the subscription should be switched off); a URL the SSRF guard
refuses is ``failed`` at once (retrying cannot help); anything else (another status, a
network error, a timeout) is ``retry`` at :func:`next_attempt`, or ``failed`` when the
attempts are used up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta

from .delivery import DeliveryResult
from .errors import WebhookError

__all__ = ["RetryPolicy", "DEFAULT_RETRY_POLICY", "OUTCOMES", "DeliveryDecision",
           "next_attempt", "decide"]

OUTCOMES = ("delivered", "retry", "failed", "disabled")


@dataclass(frozen=True)
class RetryPolicy:
    """An exponential back-off schedule.

    Attributes
    ----------
    first_delay_s : float
        Wait after the first failed attempt, seconds.
    factor : float
        Each wait is this many times the previous one (>= 1).
    max_delay_s : float
        No wait is longer.
    max_attempts : int
        Attempts in all, the first included.
    """

    first_delay_s: float = 30.0
    factor: float = 3.0
    max_delay_s: float = 7 * 3600.0
    max_attempts: int = 10

    def __post_init__(self) -> None:
        if not (math.isfinite(self.first_delay_s) and self.first_delay_s > 0
                and math.isfinite(self.factor) and self.factor >= 1
                and math.isfinite(self.max_delay_s) and self.max_delay_s >= self.first_delay_s
                and int(self.max_attempts) == self.max_attempts and self.max_attempts >= 1):
            raise WebhookError(f"retry policy needs first_delay_s > 0, factor >= 1, "
                               f"max_delay_s >= first_delay_s, max_attempts >= 1; got {self}")

    def delay_after(self, attempt_no: int) -> float | None:
        """Seconds to wait after failed attempt ``attempt_no`` (1-based); None = give up."""
        if int(attempt_no) != attempt_no or attempt_no < 1:
            raise WebhookError(f"attempt numbers start at 1, got {attempt_no!r}")
        if attempt_no >= self.max_attempts:
            return None
        # Compare exponents rather than powers so that huge attempt numbers cannot overflow.
        steps = attempt_no - 1
        ratio = self.max_delay_s / self.first_delay_s
        if self.factor > 1 and steps * math.log(self.factor) >= math.log(ratio):
            return self.max_delay_s
        return min(self.first_delay_s * self.factor ** steps, self.max_delay_s)

    def delays(self) -> tuple[float, ...]:
        """Every wait of the schedule, in order (``max_attempts - 1`` of them)."""
        return tuple(self.delay_after(n) for n in range(1, self.max_attempts))


DEFAULT_RETRY_POLICY = RetryPolicy()


def next_attempt(attempt_no: int, now: datetime,
                 policy: RetryPolicy = DEFAULT_RETRY_POLICY) -> datetime | None:
    """When to make attempt ``attempt_no + 1`` after attempt ``attempt_no`` failed at ``now``.

    Returns None when ``attempt_no`` was the last allowed attempt.
    """
    delay = policy.delay_after(attempt_no)
    return None if delay is None else now + timedelta(seconds=delay)


@dataclass(frozen=True)
class DeliveryDecision:
    """What to record after an attempt.

    Attributes
    ----------
    outcome : str
        One of :data:`OUTCOMES`.
    next_attempt_at : datetime or None
        Set only for ``retry``.
    reason : str
        One line for the delivery log.
    """

    outcome: str
    next_attempt_at: datetime | None
    reason: str


def decide(attempt_no: int, result: DeliveryResult, now: datetime,
           policy: RetryPolicy = DEFAULT_RETRY_POLICY) -> DeliveryDecision:
    """The outcome of attempt ``attempt_no`` (1-based) that ended at ``now`` with ``result``."""
    if result.ok:
        return DeliveryDecision("delivered", None, f"HTTP {result.status_code}")
    if result.status_code == 410:
        return DeliveryDecision("disabled", None, "HTTP 410 Gone: the receiver asks to be disabled")
    if result.kind == "refused":
        return DeliveryDecision("failed", None, result.error or "refused by the SSRF guard")
    reason = result.error or f"HTTP {result.status_code}"
    when = next_attempt(attempt_no, now, policy)
    if when is None:
        return DeliveryDecision("failed", None, f"{reason}; gave up after {attempt_no} attempts")
    return DeliveryDecision("retry", when, reason)
