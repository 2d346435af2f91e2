"""/api/v1/berths: create, list (pages, sorting, filter), read, change, delete; conflicts."""

from __future__ import annotations

import pytest
from resources_support import add_source, resource_api  # noqa: F401

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

URL = "/api/v1/berths"


def _make(api, name: str, **fields):  # noqa: ANN001, ANN202
    answer = api.client.post(URL, json={"name": name, **fields}, headers=api.admin)
    assert answer.status_code == 201, answer.text
    return answer


def test_a_berth_is_created_read_changed_and_deleted(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    made = _make(api, "Quay 4", water_depth_m=16.5, quay_heading_deg=287.0)
    body = made.json()
    assert made.headers["location"] == f"{URL}/{body['id']}"
    assert (body["name"], body["water_depth_m"], body["quay_heading_deg"]) == ("Quay 4", 16.5, 287.0)
    assert api.client.get(f"{URL}/{body['id']}", headers=api.viewer).json() == body
    changed = api.client.patch(f"{URL}/{body['id']}", json={"description": "north end",
                                                            "water_depth_m": None},
                               headers=api.admin).json()
    assert changed["description"] == "north end" and changed["water_depth_m"] is None
    assert changed["name"] == "Quay 4"  # absent fields are kept
    assert api.client.delete(f"{URL}/{body['id']}", headers=api.admin).status_code == 204
    gone = api.client.get(f"{URL}/{body['id']}", headers=api.viewer)
    assert gone.status_code == 404 and gone.json()["detail"] == f"berth {body['id']} does not exist"


def test_listing_pages_sorts_and_filters(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    for name in ("Charlie", "alpha", "Bravo", "delta pier"):
        _make(api, name)

    def names(query: str) -> tuple[list[str], int]:
        page = api.client.get(f"{URL}?{query}", headers=api.viewer).json()
        return [b["name"] for b in page["items"]], page["total"]

    assert names("sort=name") == (["Bravo", "Charlie", "alpha", "delta pier"], 4)
    assert names("sort=-id&limit=2") == (["delta pier", "Bravo"], 4)
    assert names("sort=id&limit=2&offset=2") == (["Bravo", "delta pier"], 4)
    assert names("name=HA") == (["Charlie", "alpha"], 2)  # case-insensitive
    assert names("name=%25") == ([], 0)  # a literal %, not a wildcard
    assert names("offset=10") == ([], 4)


@pytest.mark.parametrize(("body", "where"), [
    ({}, ["body", "name"]), ({"name": ""}, ["body", "name"]),
    ({"name": "x", "water_depth_m": -3}, ["body", "water_depth_m"]),
    ({"name": "x", "quay_heading_deg": 360}, ["body", "quay_heading_deg"]),
    ({"name": "x", "colour": "red"}, ["body", "colour"]),
])
def test_invalid_bodies_name_the_field(resource_api, body, where) -> None:  # noqa: ANN001, F811
    answer = resource_api.client.post(URL, json=body, headers=resource_api.admin)
    assert answer.status_code == 422
    assert any(e["loc"] == where and e["msg"] for e in answer.json()["detail"])


def test_bad_query_parameters_name_the_parameter(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    for query, name in (("limit=0", "limit"), ("limit=501", "limit"), ("offset=-1", "offset"),
                        ("sort=colour", "sort")):
        answer = api.client.get(f"{URL}?{query}", headers=api.viewer)
        assert answer.status_code == 422
        assert answer.json()["detail"][0]["loc"] == ["query", name]


def test_names_are_unique_and_a_berth_with_sources_is_kept(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    first = _make(api, "Quay 1").json()
    other = _make(api, "Quay 2").json()
    again = api.client.post(URL, json={"name": "Quay 1"}, headers=api.admin)
    assert again.status_code == 409 and "exists already" in again.json()["detail"]
    rename = api.client.patch(f"{URL}/{other['id']}", json={"name": "Quay 1"}, headers=api.admin)
    assert rename.status_code == 409
    assert api.client.patch(f"{URL}/{other['id']}", json={"name": None},
                            headers=api.admin).status_code == 422
    with api.session() as session:
        add_source(session, berth_id=first["id"])
    refused = api.client.delete(f"{URL}/{first['id']}", headers=api.admin)
    assert refused.status_code == 409 and "has 1 source(s)" in refused.json()["detail"]
    assert api.client.get(f"{URL}/{first['id']}", headers=api.viewer).status_code == 200


def test_missing_berths_are_404(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    for method, kwargs in (("get", {}), ("patch", {"json": {"name": "x"}}), ("delete", {})):
        answer = getattr(api.client, method)(f"{URL}/99", headers=api.admin, **kwargs)
        assert answer.status_code == 404 and "berth 99 does not exist" in answer.json()["detail"]


def test_ids_beyond_32_bits_are_refused_not_crashed(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    answer = api.client.get(f"{URL}/{2**40}", headers=api.viewer)
    assert answer.status_code == 422 and answer.json()["detail"][0]["loc"] == ["path", "berth_id"]
