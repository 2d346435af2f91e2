"""Users (admins manage them) and API keys (each user their own, admins everyone's):
pagination and sorting, the last admin, who may see and revoke which key. SQLite and
PostgreSQL (sorting and counting are SQL)."""

from __future__ import annotations

import pytest
from auth_support import api_key_headers, fast_argon2, make_auth_app, make_user, new_key_for  # noqa: F401

USERS = "/api/v1/users"
ME = "/api/v1/auth/me"


def _bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


@pytest.fixture
def admin_service(make_auth_app):  # noqa: ANN001, ANN201
    """(app, client, admin headers, admin id) with the admin as the only user."""
    app, client, _ = make_auth_app()
    admin_id, _ = make_user(app, "admin", email="root@port.example")
    return app, client, _bearer(new_key_for(app, admin_id)), admin_id


def test_an_admin_creates_users_and_pages_through_them(admin_service) -> None:  # noqa: ANN001
    app, client, admin, _ = admin_service
    for email, role in [("dora@port.example", "viewer"), ("Bob@Port.example", "operator"),
                        ("carl@port.example", "admin")]:
        made = client.post(USERS, headers=admin, json={"email": email, "password":
                                                      "twelve chars ok", "role": role})
        assert made.status_code == 201, made.text
        assert made.json()["email"] == email.lower() and made.json()["role"] == role
        assert "password" not in str(made.json())
    # Sorted by e-mail: bob, carl, dora, root; second page of two.
    page = client.get(USERS, headers=admin, params={"limit": 2, "offset": 2}).json()
    assert [u["email"] for u in page["items"]] == ["dora@port.example", "root@port.example"]
    assert (page["total"], page["limit"], page["offset"]) == (4, 2, 2)
    by_role = client.get(USERS, headers=admin, params={"sort": "-role", "limit": 2}).json()
    assert [u["role"] for u in by_role["items"]] == ["viewer", "operator"]
    newest = client.get(USERS, headers=admin, params={"sort": "-id", "limit": 1}).json()
    assert newest["items"][0]["email"] == "carl@port.example"


@pytest.mark.parametrize(("params", "where"), [
    ({"sort": "password_hash"}, "sort"), ({"limit": 0}, "limit"), ({"limit": 501}, "limit"),
    ({"offset": -1}, "offset"),
])
def test_bad_list_parameters_are_422_naming_the_parameter(admin_service, params, where) -> None:  # noqa: ANN001
    _, client, admin, _ = admin_service
    answer = client.get(USERS, headers=admin, params=params)
    assert answer.status_code == 422
    assert answer.json()["detail"][0]["loc"] == ["query", where]


@pytest.mark.parametrize(("body", "status", "field", "words"), [
    ({"email": "ROOT@port.example", "password": "twelve chars ok"}, 409, None, "exists"),
    ({"email": "new@port.example", "password": "elevenchars"}, 422, "password",
     "has 11 characters; use at least 12"),
    ({"email": "new@port.example", "password": "aaaaaaaaaaaaaaa"}, 422, "password",
     "distinct"),
    ({"email": "no-at-sign", "password": "twelve chars ok"}, 422, "email", "name@host"),
    ({"email": "new@port.example", "password": "twelve chars ok", "role": "root"}, 422,
     "role", "viewer"),
    ({"email": "new@port.example", "password": "twelve chars ok", "admin": True}, 422,
     "admin", "Extra inputs"),
])
def test_a_user_that_cannot_be_made_is_refused_with_the_reason(admin_service, body, status,  # noqa: ANN001
                                                                field, words) -> None:
    _, client, admin, _ = admin_service
    answer = client.post(USERS, headers=admin, json=body)
    assert answer.status_code == status, answer.text
    if field is None:
        assert words in answer.json()["detail"]
    else:
        [problem] = answer.json()["detail"]
        assert problem["loc"] == ["body", field] and words in problem["msg"]
        assert not problem["msg"].startswith("Value error")


@pytest.mark.parametrize("role", ["viewer", "operator"])
def test_only_admins_manage_users(make_auth_app, role) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    headers = api_key_headers(app, role)
    me = client.get(ME, headers=headers).json()
    other_id, _ = make_user(app, "viewer")
    body = {"email": "x@port.example", "password": "twelve chars ok"}
    for method, path, json in [("GET", USERS, None), ("POST", USERS, body),
                               ("PATCH", f"{USERS}/{me['id']}", {"role": "admin"}),
                               ("GET", f"{USERS}/{other_id}", None),
                               ("GET", "/api/v1/api-keys", None)]:
        answer = client.request(method, path, json=json, headers=headers)
        assert answer.status_code == 403, (method, path, answer.text)
        assert client.request(method, path, json=json).status_code == 401
    own = client.get(f"{USERS}/{me['id']}", headers=headers)  # one's own record: yes
    assert own.status_code == 200 and own.json()["role"] == role


def test_the_last_active_admin_stays(admin_service) -> None:  # noqa: ANN001
    app, client, admin, admin_id = admin_service
    for change in ({"role": "operator"}, {"active": False}):
        refused = client.patch(f"{USERS}/{admin_id}", headers=admin, json=change)
        assert refused.status_code == 409 and "last active admin" in refused.json()["detail"]
    second = client.post(USERS, headers=admin, json={"email": "two@port.example", "password":
                                                    "twelve chars ok", "role": "admin"}).json()
    demoted = client.patch(f"{USERS}/{admin_id}", headers=admin, json={"role": "operator"})
    assert demoted.status_code == 200 and demoted.json()["role"] == "operator"
    # The key acts with its owner's role of now, not of when it was made.
    assert client.get(USERS, headers=admin).status_code == 403
    assert client.patch(f"{USERS}/999", headers=api_key_headers(app, "admin"),
                        json={"active": False}).status_code == 404
    assert second["role"] == "admin"


def test_users_manage_their_own_keys_and_admins_everyones(make_auth_app) -> None:  # noqa: ANN001
    app, client, _ = make_auth_app()
    ana_id, _ = make_user(app, "viewer")
    bob_id, _ = make_user(app, "operator")
    ana, bob = _bearer(new_key_for(app, ana_id)), _bearer(new_key_for(app, bob_id))
    admin = api_key_headers(app, "admin")
    made = client.post(f"{USERS}/{ana_id}/api-keys", headers=ana, json={"name": "laptop"})
    assert made.status_code == 201 and made.json()["name"] == "laptop"
    key_id = made.json()["id"]
    # Bob may not see, make or revoke Ana's keys.
    for method, path in [("GET", f"{USERS}/{ana_id}/api-keys"),
                         ("POST", f"{USERS}/{ana_id}/api-keys"),
                         ("DELETE", f"{USERS}/{ana_id}/api-keys/{key_id}"),
                         ("DELETE", f"/api/v1/api-keys/{key_id}")]:
        answer = client.request(method, path, headers=bob, json={} if method == "POST" else None)
        assert answer.status_code == 403, (method, path, answer.text)
    assert client.delete(f"{USERS}/{bob_id}/api-keys/{key_id}", headers=bob).status_code == 404
    # The admin lists everyone's keys (prefixes only), filters by user, revokes Ana's.
    every = client.get("/api/v1/api-keys", headers=admin, params={"sort": "id"}).json()
    assert every["total"] == 4 and [k["user_id"] for k in every["items"]][:2] == [ana_id, bob_id]
    assert all("key" not in k and k["prefix"].startswith("vm_") for k in every["items"])
    anas = client.get("/api/v1/api-keys", headers=admin, params={"user_id": ana_id}).json()
    assert [k["id"] for k in anas["items"]] == [key_id, every["items"][0]["id"]]  # newest first
    assert client.delete(f"/api/v1/api-keys/{key_id}", headers=admin).status_code == 204
    listed = client.get(f"{USERS}/{ana_id}/api-keys", headers=ana).json()["items"]
    assert [k["revoked_at"] is not None for k in listed] == [True, False]
    assert client.get(ME, headers=_bearer(made.json()["key"])).status_code == 401
    assert client.delete("/api/v1/api-keys/999", headers=admin).status_code == 404
