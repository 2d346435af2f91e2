"""``vesselmotion serve --with-worker``: API and worker come up together and stop together."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from vesselmotion.workers.supervisor import WorkerSupervisor, worker_command

BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is dead too: it only waits for its parent to collect it.
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().split()[2] == "Z")


def _get_health(port: int) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health", timeout=10) as answer:
            return answer.status, json.loads(answer.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


def _wait_for_ok(port: int, process: subprocess.Popen, log: Path, limit_s: float = 60) -> dict:
    deadline = time.monotonic() + limit_s
    body: dict = {}
    while time.monotonic() < deadline:
        assert process.poll() is None, f"serve exited:\n{log.read_text()[-3000:]}"
        try:
            status, body = _get_health(port)
            if status == 200:
                return body
        except (urllib.error.URLError, ConnectionError):
            time.sleep(0.3)
    pytest.fail(f"health not ok within {limit_s} s: {body}\n{log.read_text()[-3000:]}")


@pytest.fixture
def serve(clean_env: Path):  # noqa: ANN201
    """Start ``vesselmotion serve --with-worker`` (after ``db upgrade``) on a free port."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("VM_")}
    env["VM_DATA_DIR"] = str(clean_env / "data")
    subprocess.run([str(BIN / "vesselmotion"), "db", "upgrade"], env=env, check=True,
                   capture_output=True, cwd=clean_env, timeout=60)
    port = _free_port()
    log = clean_env / "serve.log"
    with log.open("wb") as out:
        process = subprocess.Popen(
            [str(BIN / "vesselmotion"), "serve", "--with-worker", "--port", str(port)],
            env=env, cwd=clean_env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        yield process, port, log
    finally:
        found = re.search(r"celery worker started \(pid (\d+)\)", log.read_text())
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(5)
        if found:  # the worker has a process group of its own: never leave it running
            try:
                os.killpg(int(found.group(1)), signal.SIGKILL)
            except ProcessLookupError:
                pass


def _worker_pid(log: Path) -> int:
    found = re.search(r"celery worker started \(pid (\d+)\)", log.read_text())
    assert found, log.read_text()
    return int(found.group(1))


@pytest.mark.slow
def test_ctrl_c_stops_api_and_worker(serve) -> None:  # noqa: ANN001
    process, port, log = serve
    body = _wait_for_ok(port, process, log)
    assert (body["database"], body["queue"]) == ("ok", "ok")
    worker = _worker_pid(log)
    assert _alive(worker)
    process.send_signal(signal.SIGINT)  # what Ctrl-C delivers
    assert process.wait(30) == 0, log.read_text()[-3000:]
    deadline = time.monotonic() + 10
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(worker), "the worker outlived serve"


@pytest.mark.slow
def test_worker_dies_with_a_killed_supervisor(serve) -> None:  # noqa: ANN001
    process, port, log = serve
    _wait_for_ok(port, process, log)
    worker = _worker_pid(log)
    process.send_signal(signal.SIGKILL)  # no clean-up code runs: the kernel must tell the worker
    process.wait(5)
    deadline = time.monotonic() + 20
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(worker)


def _wait_for(predicate, limit_s: float = 15.0) -> bool:  # noqa: ANN001
    deadline = time.monotonic() + limit_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.05)
    return predicate()


def test_supervisor_restarts_a_worker_that_exits(tmp_path: Path) -> None:
    marker = tmp_path / "starts"
    script = f"open({str(marker)!r}, 'a').write('x')"  # writes once per start, then exits
    supervisor = WorkerSupervisor([sys.executable, "-c", script], grace_s=2)
    supervisor.start()
    try:
        ran_twice = _wait_for(lambda: marker.exists() and len(marker.read_text()) >= 2)
    finally:
        supervisor.stop()
    assert ran_twice and supervisor.restarts >= 1


def test_supervisor_kills_a_worker_that_ignores_sigterm(tmp_path: Path) -> None:
    marker = tmp_path / "ignoring"
    script = ("import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
              f"open({str(marker)!r}, 'w').close(); time.sleep(60)")
    supervisor = WorkerSupervisor([sys.executable, "-c", script], grace_s=0.5)
    supervisor.start()
    assert _wait_for(marker.exists)
    assert supervisor.stop() == -signal.SIGKILL


def test_worker_command_names_the_celery_app() -> None:
    command = worker_command(concurrency=3)
    assert command[:5] == [sys.executable, "-m", "celery", "-A",
                           "vesselmotion.workers.celery_app"]
    assert command[-2:] == ["--concurrency", "3"]
