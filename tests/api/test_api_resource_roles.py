"""Who may call each resource endpoint: viewers read, admins write; anonymous callers get
401 and roles below the endpoint's get 403 (table-driven, every endpoint x every role)."""

from __future__ import annotations

import pytest
from auth_support import ROLES
from resources_support import resource_api  # noqa: F401

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

_JSON = {"json": {"name": "x"}}
_FILE = {"files": {"file": ("f.json", b"{}")}}
# (method, path, least role, request arguments); ids that do not exist: an allowed caller
# gets past the guard (404/422), a refused one is stopped by it.
ENDPOINTS = [
    ("get", "/api/v1/berths", "viewer", {}),
    ("post", "/api/v1/berths", "admin", _JSON),
    ("get", "/api/v1/berths/999", "viewer", {}),
    ("patch", "/api/v1/berths/999", "admin", _JSON),
    ("delete", "/api/v1/berths/999", "admin", {}),
    ("get", "/api/v1/cameras", "viewer", {}),
    ("post", "/api/v1/cameras", "admin", {"json": {"berth_id": 999, "name": "c"}}),
    ("get", "/api/v1/cameras/999", "viewer", {}),
    ("patch", "/api/v1/cameras/999", "admin", _JSON),
    ("delete", "/api/v1/cameras/999", "admin", {}),
    ("put", "/api/v1/cameras/999/credentials", "admin", {"json": {"username": "u"}}),
    ("delete", "/api/v1/cameras/999/credentials", "admin", {}),
    ("get", "/api/v1/cameras/999/calibrations", "viewer", {}),
    ("post", "/api/v1/cameras/999/calibrations", "admin", {"json": {}}),
    ("post", "/api/v1/cameras/999/calibrations/images", "admin",
     {"files": {"images": ("v.png", b"x")}, "data": {"board": "chessboard:9x6:0.025"}}),
    ("get", "/api/v1/cameras/999/calibrations/1", "viewer", {}),
    ("post", "/api/v1/cameras/999/calibrations/1/activate", "admin", {}),
    ("delete", "/api/v1/cameras/999/calibrations/1", "admin", {}),
    ("get", "/api/v1/vessels", "viewer", {}),
    ("post", "/api/v1/vessels", "admin", {"json": {"name": "v"}}),
    ("get", "/api/v1/vessels/999", "viewer", {}),
    ("delete", "/api/v1/vessels/999", "admin", {}),
    ("get", "/api/v1/vessels/999/targets", "viewer", {}),
    ("get", "/api/v1/vessels/999/targets/1", "viewer", {}),
    ("get", "/api/v1/vessels/999/targets/1/mesh", "viewer", {}),
    ("put", "/api/v1/vessels/999/targets/1/mesh", "admin", _FILE),
    ("get", "/api/v1/sources", "viewer", {}),
    ("get", "/api/v1/sources/999", "viewer", {}),
    ("delete", "/api/v1/sources/999", "admin", {}),
    ("get", "/api/v1/sources/999/motions", "viewer", {}),
    ("get", "/api/v1/berths/999/motions", "viewer", {}),
    ("get", "/api/v1/sources/999/motions.csv", "viewer", {}),
    ("get", "/api/v1/sources/999/motions.parquet", "viewer", {}),
    ("get", "/api/v1/sources/999/motions.json", "viewer", {}),
    ("get", "/api/v1/sources/999/statistics", "viewer", {}),
    ("get", "/api/v1/berths/999/statistics", "viewer", {}),
    ("get", "/api/v1/sources/999/spectrum", "viewer", {}),
]


def test_the_table_covers_every_resource_route(resource_api) -> None:  # noqa: ANN001, F811
    mine = ("/api/v1/berths", "/api/v1/cameras", "/api/v1/vessels", "/api/v1/sources")
    others = ("/live", "/criteria", "/alarms", "/ukc", "/frame", "/overlay", "/snapshot")
    routes = {(m.lower(), p) for route in resource_api.app.routes
              for m in getattr(route, "methods", ()) for p in [getattr(route, "path", "")]
              if p.startswith(mine) and not any(o in p for o in others) and m != "HEAD"}
    listed = {(m, _template(p)) for m, p, _, _ in ENDPOINTS}
    assert routes <= listed, sorted(routes - listed)


def _template(path: str) -> str:
    """``/api/v1/berths/999`` -> ``/api/v1/berths/{berth_id}`` (the route's path)."""
    parts = path.split("/")
    out = []
    for i, part in enumerate(parts):
        if part.isdigit():
            previous = parts[i - 1]
            out.append({"berths": "{berth_id}", "cameras": "{camera_id}", "vessels": "{vessel_id}",
                        "sources": "{source_id}", "calibrations": "{calibration_id}",
                        "targets": "{target_id}"}[previous])
        else:
            out.append(part)
    return "/".join(out)


def test_each_role_is_let_in_or_refused(resource_api) -> None:  # noqa: ANN001, F811
    """One app for the whole table; every mismatch is listed at the end."""
    api = resource_api
    problems = []
    for method, path, least, kwargs in ENDPOINTS:
        call = getattr(api.client, method)
        anonymous = call(path, **kwargs)
        if anonymous.status_code != 401 or "bearer" not in anonymous.headers.get(
                "www-authenticate", "").lower():
            problems.append((method, path, "anonymous", anonymous.status_code))
        for role in ROLES:
            answer = call(path, headers=api.headers[role], **kwargs)
            allowed = ROLES.index(role) >= ROLES.index(least)
            if allowed and answer.status_code in (401, 403):
                problems.append((method, path, role, answer.status_code, "refused"))
            if not allowed and (answer.status_code != 403
                                or f"needs the {least} role" not in answer.json()["detail"]):
                problems.append((method, path, role, answer.status_code, "let in"))
    assert problems == []
