"""Tasks. Each is thin: it opens what it needs from Settings and calls the layers above."""

from __future__ import annotations

from celery import shared_task

__all__ = ["ping", "PING_TASK"]

PING_TASK = "vesselmotion.ping"


@shared_task(name=PING_TASK, ignore_result=False, acks_late=False)
def ping() -> str:
    """Answer "pong": proves that a worker consumes the queue and can store results."""
    return "pong"
