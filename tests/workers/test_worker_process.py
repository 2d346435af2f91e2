"""A real Celery worker process answers the ping task, on the embedded broker and on Redis."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from vesselmotion.settings import load_settings
from vesselmotion.workers.celery_app import create_celery
from vesselmotion.workers.health import queue_status


def _wait_until_ok(app, worker, limit_s: float = 45.0) -> str:  # noqa: ANN001
    deadline = time.monotonic() + limit_s
    status = "not asked yet"
    while time.monotonic() < deadline:
        assert worker.process.poll() is None, f"worker exited:\n{worker.log_tail()}"
        status = queue_status(app, timeout_s=2.0)
        if status == "ok":
            return status
    pytest.fail(f"no ping answered in {limit_s} s (last: {status}):\n{worker.log_tail()}")


def _variables(data_dir: Path, broker: str | None) -> dict[str, str]:
    variables = {"VM_DATA_DIR": str(data_dir)}
    if broker:
        variables["VM_BROKER_URL"] = broker
    return variables


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["embedded", pytest.param("redis", marks=pytest.mark.redis)])
def test_worker_answers_ping_then_stops(backend: str, clean_env: Path, start_worker,
                                        request: pytest.FixtureRequest) -> None:
    broker = request.getfixturevalue("redis_test_url") if backend == "redis" else None
    variables = _variables(clean_env / "data", broker)
    settings = load_settings(env_file=None, data_dir=clean_env / "data", broker_url=broker)
    app = create_celery(settings)
    assert queue_status(app, timeout_s=0.5) == "no worker answered a ping within 0.5 s"
    worker = start_worker(variables)
    assert _wait_until_ok(app, worker) == "ok"
    worker.stop()
    assert worker.process.returncode is not None
    assert queue_status(app, timeout_s=0.5).startswith("no worker answered")


def test_unreachable_broker_is_reported_not_raised(clean_env: Path) -> None:
    settings = load_settings(env_file=None, broker_url="redis://127.0.0.1:1/0")
    status = queue_status(create_celery(settings), timeout_s=0.5)
    assert status.startswith("broker unreachable (")
    assert "\n" not in status


def test_embedded_broker_folders_are_created(clean_env: Path) -> None:
    settings = load_settings(env_file=None)
    create_celery(settings)
    for folder in ("queue", "control", "results"):
        assert (settings.celery_dir / folder).is_dir()


def test_worker_settings_are_safe_for_long_tasks(clean_env: Path) -> None:
    conf = create_celery(load_settings(env_file=None)).conf
    assert conf.task_acks_late and conf.task_reject_on_worker_lost
    assert conf.worker_prefetch_multiplier == 1
    assert conf.broker_url.startswith("filesystem://")


def test_redis_settings_give_a_redis_app(clean_env: Path) -> None:
    conf = create_celery(load_settings(env_file=None, broker_url="redis://q:6379/2")).conf
    assert conf.broker_url == "redis://q:6379/2" and conf.result_backend == "redis://q:6379/2"
    assert conf.broker_transport_options["visibility_timeout"] >= 3600
