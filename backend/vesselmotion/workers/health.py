"""Is the task queue usable? Broker reachable, and a worker really answering a ping."""

from __future__ import annotations

from celery import Celery
from celery.exceptions import TimeoutError as CeleryTimeout

from .tasks import PING_TASK

__all__ = ["queue_status", "OK"]

OK = "ok"


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return f"{type(err).__name__}: {text}"[:300]


def _broker_problem(app: Celery) -> str | None:
    try:
        with app.connection_for_write() as connection:
            connection.ensure_connection(max_retries=1, interval_start=0, interval_step=0,
                                         timeout=5)
    except Exception as err:  # noqa: BLE001 - every failure is reported, none raised
        return f"broker unreachable ({_one_line(err)})"
    return None


def queue_status(app: Celery, timeout_s: float) -> str:
    """"ok" when a worker answered the ping task within ``timeout_s``, else why not.

    The ping expires after ``timeout_s`` so that a worker started later does not run a
    backlog of stale pings.
    """
    problem = _broker_problem(app)
    if problem:
        return problem
    result = None
    try:
        result = app.send_task(PING_TASK, expires=timeout_s)
        answer = result.get(timeout=timeout_s, interval=0.05)
    except CeleryTimeout:
        return f"no worker answered a ping within {timeout_s:g} s"
    except Exception as err:  # noqa: BLE001
        return f"ping failed ({_one_line(err)})"
    finally:
        if result is not None:
            _forget(result)
    return OK if answer == "pong" else f"unexpected ping answer {answer!r}"


def _forget(result) -> None:  # noqa: ANN001 - celery AsyncResult
    try:
        result.forget()
    except Exception:  # noqa: BLE001, S110 - cleaning up a health probe must never fail it
        pass
