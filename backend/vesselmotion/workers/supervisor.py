"""Run one Celery worker process next to the API (``vesselmotion serve --with-worker``).

The worker runs in its own session, so Ctrl-C reaches only the API process, which then
stops the worker in order: SIGTERM (Celery's warm shutdown: the running task finishes),
SIGKILL after a grace period. On Linux the worker also gets SIGTERM if the API process
dies without cleaning up (see ``guard``). A worker that exits on its own is restarted
with back-off.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import threading
import time

__all__ = ["WorkerSupervisor", "worker_command"]

log = logging.getLogger(__name__)

APP_MODULE = "vesselmotion.workers.celery_app"
_MAX_BACKOFF_S = 30.0
_STABLE_S = 60.0  # a worker up this long is healthy again: back-off restarts from 1 s


def worker_command(concurrency: int = 1, loglevel: str = "INFO") -> list[str]:
    """The command line of one worker process (the same as in docker-compose.yml)."""
    return [sys.executable, "-m", "celery", "-A", APP_MODULE, "worker",
            "--loglevel", loglevel, "--concurrency", str(concurrency)]


class WorkerSupervisor:
    """Start, watch and stop one worker process."""

    def __init__(self, command: list[str], grace_s: float = 15.0) -> None:
        self.command = command
        self.grace_s = grace_s
        self._process: subprocess.Popen[bytes] | None = None
        self._stopping = threading.Event()
        self._watcher: threading.Thread | None = None
        self.restarts = 0

    @property
    def pid(self) -> int | None:
        """The current worker's process id (None before start)."""
        return None if self._process is None else self._process.pid

    def start(self) -> None:
        """Start the worker and a thread that restarts it if it exits on its own."""
        # The watcher thread spawns every worker (the first one too): the kernel's parent
        # death signal follows the thread that forked, and this one lives until stop().
        ready = threading.Event()
        failure: list[BaseException] = []
        self._watcher = threading.Thread(target=self._watch, args=(ready, failure),
                                         name="worker-watch", daemon=True)
        self._watcher.start()
        ready.wait()
        if failure:
            raise failure[0]

    def _spawn(self) -> None:
        guarded = [sys.executable, "-m", "vesselmotion.workers.guard", str(os.getpid()),
                   *self.command]
        self._process = subprocess.Popen(guarded, start_new_session=True)
        log.info("celery worker started (pid %d)", self._process.pid)

    def _watch(self, ready: threading.Event, failure: list[BaseException]) -> None:
        try:
            self._spawn()
        except BaseException as err:  # noqa: BLE001 - handed to start(), which raises it
            failure.append(err)
            return
        finally:
            ready.set()
        backoff_s = 1.0
        while not self._stopping.is_set():
            assert self._process is not None
            started_s = time.monotonic()
            code = self._process.wait()
            if self._stopping.is_set():
                return
            backoff_s = 1.0 if time.monotonic() - started_s > _STABLE_S else backoff_s
            log.error("celery worker exited with status %s; restarting in %.0f s", code, backoff_s)
            if self._stopping.wait(backoff_s):
                return
            self.restarts += 1
            self._spawn()
            backoff_s = min(2 * backoff_s, _MAX_BACKOFF_S)

    def stop(self) -> int | None:
        """Stop the worker (SIGTERM, then SIGKILL after ``grace_s``); its exit status."""
        self._stopping.set()
        process = self._process
        if process is None:
            return None
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(self.grace_s)
            except subprocess.TimeoutExpired:
                log.warning("celery worker did not stop within %.0f s: killing it", self.grace_s)
                process.kill()
                process.wait()
        if self._watcher is not None:
            self._watcher.join(timeout=5)
        return process.returncode
