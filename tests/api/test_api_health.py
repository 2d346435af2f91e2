"""``/api/health`` reports ok only when a real worker answered, in both set-ups."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from vesselmotion.api.app import create_app
from vesselmotion.db import migrate
from vesselmotion.settings import load_settings


def _health_when_ready(client: TestClient, worker, limit_s: float = 45.0) -> dict:  # noqa: ANN001
    deadline = time.monotonic() + limit_s
    body: dict = {}
    while time.monotonic() < deadline:
        assert worker.process.poll() is None, f"worker exited:\n{worker.log_tail()}"
        answer = client.get("/api/health")
        body = answer.json()
        if answer.status_code == 200:
            return body
    pytest.fail(f"health never ok within {limit_s} s: {body}\n{worker.log_tail()}")


@pytest.mark.slow
def test_embedded_health_with_a_real_worker(clean_env: Path, start_worker) -> None:
    settings = load_settings(env_file=None)
    migrate.upgrade(settings.database_url)
    with TestClient(create_app(settings)) as client:
        worker = start_worker({"VM_DATA_DIR": str(settings.data_dir)})
        body = _health_when_ready(client, worker)
        assert (body["database"], body["queue"]) == ("ok", "ok")
        worker.stop()
        after = client.get("/api/health")
    assert after.status_code == 503
    assert after.json()["queue"].startswith("no worker answered")


@pytest.mark.slow
@pytest.mark.postgres
@pytest.mark.redis
def test_production_health_with_postgres_redis_and_a_real_worker(
        clean_env: Path, start_worker, pg_schema_url: str, redis_test_url: str) -> None:
    variables = {"VM_ENVIRONMENT": "production",
                 "VM_SECRET_KEY": "Q7w-e9R_t1Y-u3I_o5P-a2S_d4F-g6H-j8K",
                 "VM_DATABASE_URL": pg_schema_url, "VM_BROKER_URL": redis_test_url,
                 "VM_REDIS_URL": redis_test_url, "VM_DATA_DIR": str(clean_env / "data")}
    settings = load_settings(env_file=None, **{k[3:].lower(): v for k, v in variables.items()})
    assert settings.result_backend == redis_test_url
    migrate.upgrade(settings.database_url)
    with TestClient(create_app(settings)) as client:
        worker = start_worker(variables)
        body = _health_when_ready(client, worker)
    assert (body["database"], body["queue"]) == ("ok", "ok")
