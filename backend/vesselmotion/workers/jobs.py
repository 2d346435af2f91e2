"""Celery tasks of processing jobs, and the reclaim loop that restarts abandoned ones.

- ``vesselmotion.process_job(job_id)``: :func:`~.job_runner.run_job` in this worker. The
  API queues one per range, so idle workers join a job; a task that finds nothing left to
  claim returns at once.
- The **reclaim loop**: no broker is relied on to redeliver the task of a killed worker
  (the embedded one never does, Redis only after its visibility timeout of hours). Each
  worker's main process therefore runs a thread, started when the worker is ready, that
  queues ``process_job`` for every job with a range whose lease expired (its worker died)
  or with pending ranges that nobody holds, then sleeps until the next live lease could
  expire (at most a minute). Its first pass also covers queued jobs, whose task may have
  died with the previous worker. Several workers doing this at once only queue tasks that
  find nothing to claim.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid
from datetime import datetime

from celery import Celery, shared_task
from celery.signals import worker_ready, worker_shutdown
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from ..db.base import utcnow
from ..db.repositories import jobs as job_repo
from ..db.session import engine_from_settings, session_factory, session_scope
from ..live.channel import channel_from_settings
from ..settings import Settings, load_settings
from .job_runner import run_job

__all__ = ["PROCESS_JOB_TASK", "process_job", "queue_job", "reclaim_once", "sessions_for",
           "worker_owner"]

log = logging.getLogger(__name__)

PROCESS_JOB_TASK = "vesselmotion.process_job"
_MAX_SLEEP_S = 60.0
_MIN_SLEEP_S = 1.0

_factories: dict[tuple[int, str], sessionmaker[Session]] = {}
_reclaimer: dict[str, threading.Event] = {}


def sessions_for(settings: Settings) -> sessionmaker[Session]:
    """Sessions on the settings' database, one engine per process.

    Keyed by process id: a pool process forked from the worker's main process must not
    share the main process's pooled connections.
    """
    key = (os.getpid(), settings.database_url or "")
    if key not in _factories:
        _factories[key] = session_factory(engine_from_settings(settings))
    return _factories[key]


def worker_owner() -> str:
    """A lease owner name unique to one task run: host, process, random suffix."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


def queue_job(app: Celery, job_id: int, copies: int = 1) -> None:
    """Queue ``copies`` process_job tasks of a job (one per range lets N workers share it)."""
    for _ in range(max(1, copies)):
        app.send_task(PROCESS_JOB_TASK, args=[job_id])


@shared_task(name=PROCESS_JOB_TASK, ignore_result=True)
def process_job(job_id: int) -> str | None:
    """Work on a job until no range is left to claim; the job's status afterwards."""
    settings = load_settings()
    channel = channel_from_settings(settings)
    try:
        # With Redis (production) the dashboard's live feed of the berth shows the progress;
        # in the embedded default the channel is this process's own and the API is polled.
        result = run_job(sessions_for(settings), int(job_id), worker_owner(),
                         progress=lambda message: channel.publish(message["berth_id"], message))
    finally:
        channel.close()
    log.info("job %d: %d range(s) finished here; job %s", job_id, result.ranges_done, result.status)
    return result.status


def reclaim_once(factory: sessionmaker[Session], app: Celery,
                 include_queued: bool = False) -> datetime | None:
    """Queue a task for every job that needs a worker; when the next live lease expires."""
    with session_scope(factory) as session:
        found = job_repo.reclaimable_jobs(session, include_queued=include_queued)
    for job_id in found.job_ids:
        log.warning("job %d has ranges no live worker holds: queueing it again", job_id)
        queue_job(app, job_id)
    return found.next_expiry


def _reclaim_loop(app: Celery, stop: threading.Event) -> None:
    include_queued = True
    while True:
        sleep_s = _MAX_SLEEP_S
        try:
            next_expiry = reclaim_once(sessions_for(load_settings()), app, include_queued)
            include_queued = False
            if next_expiry is not None:
                wait_s = (next_expiry - utcnow()).total_seconds() + 0.5
                sleep_s = min(max(wait_s, _MIN_SLEEP_S), _MAX_SLEEP_S)
        except (SQLAlchemyError, OSError) as err:
            # An unmigrated or unreachable database must not stop the worker; say so and retry.
            log.warning("reclaim pass skipped: %s", " ".join(str(err).split())[:300])
        except Exception:  # noqa: BLE001 - the loop must survive anything a pass raises
            log.exception("reclaim pass failed")
        if stop.wait(sleep_s):
            return


@worker_ready.connect
def _start_reclaimer(sender=None, **_kwargs) -> None:  # noqa: ANN001 - celery's signal API
    app = sender.app if sender is not None else None
    if app is None or "loop" in _reclaimer:
        return
    stop = _reclaimer["loop"] = threading.Event()
    threading.Thread(target=_reclaim_loop, args=(app, stop), name="vm-reclaim", daemon=True).start()


@worker_shutdown.connect
def _stop_reclaimer(**_kwargs) -> None:
    stop = _reclaimer.pop("loop", None)
    if stop is not None:
        stop.set()
