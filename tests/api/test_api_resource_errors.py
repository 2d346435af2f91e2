"""Error answers: database conflicts are 409 in words, out-of-range numbers 422, anything
unexpected 500 with an id; never SQL or a stack trace in the body."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from resources_support import resource_api  # noqa: F401

from vesselmotion.api.routers import berths as berths_router
from vesselmotion.db.repositories import berths as berth_repo

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)


def _clean(body: str) -> bool:
    return not any(w in body for w in ("Traceback", "INSERT", "SELECT", "sqlalchemy", "sqlite3"))


def test_a_constraint_hit_by_a_race_is_a_409_in_words(resource_api, monkeypatch) -> None:  # noqa: ANN001, F811
    api = resource_api
    assert api.client.post("/api/v1/berths", json={"name": "Q"}, headers=api.admin).status_code == 201
    # As if a second request had passed the name check just before the first committed.
    monkeypatch.setattr(berths_router, "_name_free", lambda *_: None)
    answer = api.client.post("/api/v1/berths", json={"name": "Q"}, headers=api.admin)
    assert answer.status_code == 409 and "conflicts with stored data" in answer.json()["detail"]
    assert _clean(answer.text)


def test_a_number_too_large_for_the_database_is_a_422(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    answer = api.client.get(f"/api/v1/jobs/{2**70}", headers=api.admin)
    assert answer.status_code == 422 and "out of range" in answer.json()["detail"]
    assert _clean(answer.text)


@pytest.mark.parametrize("error", [RuntimeError("SELECT * FROM users"), OverflowError("x")])
def test_an_unexpected_error_is_a_500_with_an_id_only(resource_api, monkeypatch, error) -> None:  # noqa: ANN001, F811
    api = resource_api

    def broken(*_args, **_kwargs):  # noqa: ANN002, ANN003, ANN202
        raise error

    monkeypatch.setattr(berth_repo, "page_berths", broken)
    # As a server answers: the error is not raised into the test, the handler's body is sent.
    with TestClient(api.app, raise_server_exceptions=False) as client:
        answer = client.get("/api/v1/berths", headers=api.viewer)
    assert answer.status_code == 500
    assert answer.json()["detail"].startswith("internal error (id ") and _clean(answer.text)
