"""Schemathesis over the app's OpenAPI schema, as an admin (API key): no 5xx, no stack
trace or SQL in any answer.

Every operation gets a few generated requests (derandomised, so a run is repeatable);
half of them aim at rows that exist (a berth, camera, calibration, vessel, target and a
source with samples), so that the handlers behind the 404s are reached too. A fresh admin
key is made before each operation (a generated request may revoke or demote the last one).
Left out, with the reason (LEFT_OUT): the health check (503 by design when no worker
answers), the SSE stream (never ends) and the operations that reach out to the network
(camera snapshots, webhook test sends and redeliveries).
"""

from __future__ import annotations

import hashlib

import pytest
import schemathesis
from auth_support import api_key_headers
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from resources_support import add_source, sample_rows

from vesselmotion.api.app import create_app
from vesselmotion.db.repositories import cameras, jobs, vessels
from vesselmotion.db.session import session_scope
from vesselmotion.settings import load_settings

pytestmark = [pytest.mark.parametrize("db_url", ["sqlite"], indirect=True), pytest.mark.slow]

EXAMPLES = 4
LEFT_OUT = {
    "GET /api/health": "503 by design without a worker (tests/api/test_api_health.py)",
    "GET /api/v1/berths/{berth_id}/live": "Server-Sent Events: the answer never ends",
    "GET /api/v1/cameras/{camera_id}/snapshot": "connects to the camera's stream",
    "POST /api/v1/webhooks/{subscription_id}/test": "sends HTTP to the subscriber",
    "POST /api/v1/webhook-deliveries/{delivery_id}/redeliver": "sends HTTP to the subscriber",
}
_LEAKS = ("Traceback (most recent call last)", "sqlalchemy.", "SELECT ", "INSERT INTO ",
          "psycopg", "sqlite3.")
CAMERA = {"image_size": [640, 480], "camera_matrix": [[500, 0, 320], [0, 500, 240], [0, 0, 1]],
          "dist_coeffs": [0, 0, 0, 0, 0]}


def _known_rows(app) -> dict[str, int]:  # noqa: ANN001
    """Rows that exist, by the path parameter that names them."""
    with session_scope(app.state.sessions) as session:
        source_id = add_source(session, sample_rows(2000, lost=range(50, 60)), scale=50.0)
        from vesselmotion.db.repositories import sources
        source = sources.get_source(session, source_id)
        calibration = cameras.add_calibration(session, source.camera_id, CAMERA)
        vessel = vessels.get_vessel(session, source.vessel_id)
        target = vessels.add_target(session, vessel.id, "pts", "points",
                                    {n: [float(i), 0.0, 0.0] for i, n in enumerate("abcd")})
        job = jobs.create_job(session, source_id, frames_total=2000)
        return {"berth_id": source.berth_id, "camera_id": source.camera_id,
                "calibration_id": calibration.id, "vessel_id": vessel.id, "target_id": target.id,
                "source_id": source_id, "stream_id": source_id, "job_id": job.id}


def _request(case, known: dict[str, int], headers: dict[str, str]) -> dict:  # noqa: ANN001
    """httpx arguments of a generated case, pointed half the time at existing rows."""
    if case.path_parameters:
        digest = hashlib.sha256(repr(sorted(case.path_parameters.items())).encode()).digest()
        if digest[0] % 2:
            case.path_parameters = {k: known.get(k, v) for k, v in case.path_parameters.items()}
    kwargs = case.as_transport_kwargs(base_url="http://testserver")
    kwargs.pop("cookies", None)
    kwargs["headers"] = {k: v for k, v in (kwargs.get("headers") or {}).items()
                         if k.lower() not in ("authorization", "cookie")} | headers
    data = kwargs.pop("data", None)
    if isinstance(data, (bytes, str)):
        kwargs["content"] = data
    elif data is not None:
        kwargs["data"] = data
    if kwargs.get("files"):
        # requests sends any value as a part; httpx (the TestClient) needs text or bytes.
        kwargs["files"] = [(name, (part[0], _text(part[1]), *part[2:]))
                           for name, part in kwargs["files"]]
    return kwargs


def _text(value: object) -> bytes | str:
    return value if isinstance(value, (bytes, str)) else str(value)


def test_no_operation_answers_a_server_error(clean_env, migrated_url) -> None:  # noqa: ANN001
    settings_ = load_settings(env_file=None, data_dir=clean_env / "data",
                              database_url=migrated_url, anonymous_role="none")
    app = create_app(settings_)
    known = _known_rows(app)
    schema = schemathesis.openapi.from_dict(app.openapi())
    operations = [result.ok() for result in schema.get_all_operations()]
    # Ours first while the rows are there; each operation with a fresh admin key.
    operations.sort(key=lambda op: not op.path.startswith(("/api/v1/berths", "/api/v1/cameras",
                                                           "/api/v1/vessels", "/api/v1/sources")))
    problems: list[str] = []
    client = TestClient(app, raise_server_exceptions=False)
    for operation in operations:
        if operation.label in LEFT_OUT:
            continue
        headers = api_key_headers(app, "admin")

        @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(case=operation.as_strategy())
        def fuzz(case) -> None:  # noqa: ANN001
            kwargs = _request(case, known, headers)
            try:
                answer = client.request(**kwargs)
            except Exception as err:  # noqa: BLE001 - e.g. a header the client cannot send
                if "header" not in str(err).lower():
                    problems.append(f"{operation.label}: {type(err).__name__}: {err}")
                return
            leaked = [w for w in _LEAKS if w in answer.text]
            if answer.status_code >= 500 or leaked:
                problems.append(f"{operation.label} -> {answer.status_code} {leaked} "
                                f"{answer.text[:200]!r} for {kwargs.get('url')}")

        fuzz()
    client.close()
    assert problems == [], "\n".join(problems)
