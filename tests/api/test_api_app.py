"""The app factory: static front page, health states, errors without stack traces."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from starlette.routing import Mount

from vesselmotion import __version__
from vesselmotion.api.app import create_app
from vesselmotion.db import migrate
from vesselmotion.errors import FormatError, PoseError
from vesselmotion.settings import load_settings

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def settings(clean_env: Path):  # noqa: ANN201
    """Embedded settings in a temporary data folder, with a short ping timeout."""
    return load_settings(env_file=None, worker_ping_timeout_s=0.3, max_upload_bytes=1000)


def _client(settings) -> TestClient:  # noqa: ANN001
    return TestClient(create_app(settings))


def _add_route(app, method: str, path: str, endpoint) -> None:  # noqa: ANN001
    """Add a test route ahead of the front end's catch-all mount at "/"."""
    app.add_api_route(path, endpoint, methods=[method])
    app.router.routes.sort(key=lambda route: isinstance(route, Mount))  # stable: mount last


def test_front_page_is_the_frontend_index(settings) -> None:  # noqa: ANN001
    with _client(settings) as client:
        page = client.get("/")
    assert page.status_code == 200
    assert page.text == (REPO / "frontend" / "index.html").read_text()


def test_health_says_what_is_wrong_without_lying(settings) -> None:  # noqa: ANN001
    with _client(settings) as client:
        before = client.get("/api/health")
        migrate.upgrade(settings.database_url)
        after = client.get("/api/health")
    assert before.status_code == 503
    assert before.json() == {"database": "not migrated: run `vesselmotion db upgrade`",
                             "queue": "no worker answered a ping within 0.3 s",
                             "version": __version__}
    assert after.status_code == 503
    assert after.json()["database"] == "ok"
    assert after.json()["queue"] != "ok"


def test_unreachable_database_and_broker_are_reported(clean_env: Path) -> None:
    settings = load_settings(env_file=None, worker_ping_timeout_s=0.3,
                             database_url="postgresql+psycopg://nobody:pw@127.0.0.1:1/none",
                             broker_url="redis://127.0.0.1:1/0")
    with _client(settings) as client:
        body = client.get("/api/health").json()
    assert body["database"].startswith("unreachable (OperationalError")
    assert body["queue"].startswith("broker unreachable (")
    assert "pw@" not in body["database"]


def test_typed_errors_become_4xx_with_their_words(settings) -> None:  # noqa: ANN001
    app = create_app(settings)

    def _format() -> None:
        raise FormatError("vessel.json", "targets[0].size", "three positive numbers")

    def _pose() -> None:
        raise PoseError("only 2 points visible; need at least 4")

    _add_route(app, "GET", "/api/boom/format", _format)
    _add_route(app, "GET", "/api/boom/pose", _pose)

    with TestClient(app) as client:
        fmt, pose = client.get("/api/boom/format"), client.get("/api/boom/pose")
    assert (fmt.status_code, fmt.json()) == (
        422, {"detail": "vessel.json: targets[0].size: three positive numbers"})
    assert (pose.status_code, pose.json()) == (
        400, {"detail": "only 2 points visible; need at least 4"})


def test_unexpected_errors_leak_no_stack_trace(settings, caplog) -> None:  # noqa: ANN001
    app = create_app(settings)

    def _bug() -> None:
        raise KeyError("internal-detail-xyz")

    _add_route(app, "GET", "/api/boom/bug", _bug)

    with TestClient(app, raise_server_exceptions=False) as client:
        answer = client.get("/api/boom/bug")
    assert answer.status_code == 500
    text = answer.text
    assert "internal-detail-xyz" not in text and "Traceback" not in text
    assert answer.json()["detail"].startswith("internal error (id ")
    assert "internal-detail-xyz" in caplog.text  # but the server log has it


def test_oversized_bodies_are_refused_before_reading(settings) -> None:  # noqa: ANN001
    app = create_app(settings)

    def _echo() -> dict:
        return {"ok": True}

    _add_route(app, "POST", "/api/echo", _echo)

    with TestClient(app) as client:
        small = client.post("/api/echo", content=b"x" * 1000)
        large = client.post("/api/echo", content=b"x" * 1001)
    assert small.status_code == 200
    assert large.status_code == 413
    assert "VM_MAX_UPLOAD_BYTES=1000" in large.json()["detail"]


def test_api_documentation_is_served(settings) -> None:  # noqa: ANN001
    with _client(settings) as client:
        assert client.get("/openapi.json").json()["info"]["version"] == __version__
