"""/api/v1/cameras and their calibrations: files in every accepted format, board views
calibrated by the engine (against OpenCV's published figures), activation, credentials."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from resources_support import add_source, resource_api  # noqa: F401
from shared_data import CHESSBOARD_DIR

from vesselmotion.api.routers import calibrations as calibrations_router
from vesselmotion.db.repositories import cameras as camera_repo

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

CAMERA = {"image_size": [640, 480], "camera_matrix": [[532.8, 0, 342.5], [0, 532.9, 233.9], [0, 0, 1]],
          "dist_coeffs": [-0.28, 0.029, 0.0012, -0.00014, 0.15], "rms_px": 0.2}
# OpenCV's modules/python/test/test_calibration.py on its chessboard set (13 views).
PUBLISHED_RMS = 0.196334638034
PUBLISHED_K = np.array([[532.80992189, 0, 342.4952186], [0, 532.93346422, 233.8879292], [0, 0, 1]])
VIEWS = [f"left{i:02d}.jpg" for i in range(1, 15) if i != 10]


@pytest.fixture
def camera(resource_api):  # noqa: ANN001, ANN201, F811
    """(api, camera id) of a camera at a new berth."""
    api = resource_api
    berth = api.client.post("/api/v1/berths", json={"name": "Quay 1"}, headers=api.admin).json()
    made = api.client.post("/api/v1/cameras", json={"berth_id": berth["id"], "name": "cam A"},
                           headers=api.admin)
    assert made.status_code == 201, made.text
    return api, made.json()["id"]


def _calibrations(api, camera_id: int) -> str:  # noqa: ANN001
    return f"/api/v1/cameras/{camera_id}/calibrations"


def _yaml(tmp_path, camera: dict) -> bytes:  # noqa: ANN001
    path = str(tmp_path / "cam.yml")
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", camera["image_size"][0])
    fs.write("image_height", camera["image_size"][1])
    fs.write("camera_matrix", np.array(camera["camera_matrix"], dtype=float))
    fs.write("distortion_coefficients", np.array(camera["dist_coeffs"], dtype=float))
    fs.write("avg_reprojection_error", camera["rms_px"])
    fs.release()
    return (tmp_path / "cam.yml").read_bytes()


def test_camera_json_yaml_and_a_multipart_file_give_the_same_calibration(camera, tmp_path) -> None:  # noqa: ANN001
    api, camera_id = camera
    url = _calibrations(api, camera_id)
    as_json = api.client.post(url, json=CAMERA, headers=api.admin)
    assert as_json.status_code == 201, as_json.text
    yaml = _yaml(tmp_path, CAMERA)
    as_yaml = api.client.post(url, content=yaml, headers={**api.admin,
                                                         "Content-Type": "application/x-yaml"})
    as_file = api.client.post(url, files={"file": ("calib.yaml", yaml)}, headers=api.admin)
    for answer in (as_json, as_yaml, as_file):
        assert answer.status_code == 201, answer.text
        body = answer.json()
        assert body["method"] == "file" and body["image_size"] == [640, 480]
        assert body["rms_px"] == pytest.approx(0.2)
        np.testing.assert_allclose(body["camera"]["camera_matrix"], CAMERA["camera_matrix"])
        np.testing.assert_allclose(body["camera"]["dist_coeffs"], CAMERA["dist_coeffs"])
    assert as_file.json()["report"] == {"filename": "calib.yaml"}
    listed = api.client.get(url, headers=api.viewer).json()
    assert [c["active"] for c in listed] == [False, False, True]  # the newest is active
    got = api.client.get(f"/api/v1/cameras/{camera_id}", headers=api.viewer).json()
    assert got["active_calibration_id"] == as_file.json()["id"]


@pytest.mark.parametrize(("body", "content_type", "status", "words"), [
    (json.dumps({**CAMERA, "camera_matrix": [[1, 0], [0, 1]]}), "application/json", 422,
     "camera_matrix"),
    (json.dumps({**CAMERA, "dist_coeffs": [0.1, 0.2, 0.3]}), "application/json", 422,
     "dist_coeffs"),
    ("{not json", "application/json", 422, "valid JSON"),
    ("%YAML:1.0\nimage_width: 640\n", "application/x-yaml", 422, "camera_matrix"),
    ("camera", "text/plain", 415, "application/json"),
])
def test_malformed_calibrations_are_refused_with_the_field(camera, body, content_type, status,  # noqa: ANN001
                                                           words) -> None:
    api, camera_id = camera
    answer = api.client.post(_calibrations(api, camera_id), content=body,
                             headers={**api.admin, "Content-Type": content_type})
    assert answer.status_code == status, answer.text
    assert words in answer.json()["detail"]
    with api.session() as session:
        assert camera_repo.list_calibrations(session, camera_id) == []


def test_oversized_and_misnamed_files_are_refused(camera, monkeypatch) -> None:  # noqa: ANN001
    api, camera_id = camera
    url = _calibrations(api, camera_id)
    monkeypatch.setattr(calibrations_router, "MAX_CALIBRATION_BYTES", 100)
    big = api.client.post(url, content=json.dumps(CAMERA), headers={**api.admin,
                                                                    "Content-Type": "application/json"})
    assert big.status_code == 413
    monkeypatch.undo()
    wrong = api.client.post(url, files={"file": ("calib.txt", json.dumps(CAMERA))}, headers=api.admin)
    assert wrong.status_code == 415 and ".json, .yml, .yaml or .xml" in wrong.json()["detail"]
    assert api.client.post("/api/v1/cameras/99/calibrations", json=CAMERA,
                           headers=api.admin).status_code == 404


def _views(names: list[str]) -> list[tuple[str, tuple[str, bytes, str]]]:
    return [("images", (n, (CHESSBOARD_DIR / n).read_bytes(), "image/jpeg")) for n in names]


@pytest.mark.slow
def test_board_views_are_calibrated_with_opencvs_published_figures(camera) -> None:  # noqa: ANN001
    api, camera_id = camera
    answer = api.client.post(f"{_calibrations(api, camera_id)}/images", files=_views(VIEWS),
                             data={"board": "chessboard:9x6:0.025"}, headers=api.admin)
    assert answer.status_code == 201, answer.text
    body = answer.json()
    assert body["method"] == "images" and body["active"] and body["image_size"] == [640, 480]
    assert abs(body["rms_px"] - PUBLISHED_RMS) < 0.01
    assert np.abs(np.array(body["camera"]["camera_matrix"]) - PUBLISHED_K).sum() < 10
    report = body["report"]
    assert [v["view"] for v in report["per_view"]] == VIEWS and report["skipped"] == []
    per_view = np.array([v["rms_px"] for v in report["per_view"]])
    # 54 corners per view: the overall RMS is the root of the mean squared per-view RMS.
    assert np.sqrt(np.mean(per_view ** 2)) == pytest.approx(body["rms_px"], rel=1e-3)


def test_views_that_cannot_calibrate_are_refused_with_the_reason(camera) -> None:  # noqa: ANN001
    api, camera_id = camera
    url = f"{_calibrations(api, camera_id)}/images"
    bad_board = api.client.post(url, files=_views(VIEWS[:1]), data={"board": "chessboard:9x6"},
                                headers=api.admin)
    assert bad_board.status_code == 422 and "board spec" in bad_board.json()["detail"]
    not_image = api.client.post(url, files=[("images", ("notes.jpg", b"hello", "image/jpeg"))],
                                data={"board": "chessboard:9x6:0.025"}, headers=api.admin)
    assert not_image.status_code == 415 and "notes.jpg: not an image" in not_image.json()["detail"]
    blank = cv2.imencode(".png", np.zeros((480, 640), np.uint8))[1].tobytes()
    no_board = api.client.post(url, files=[("images", (f"b{i}.png", blank, "image/png"))
                                           for i in range(3)],
                               data={"board": "chessboard:9x6:0.025"}, headers=api.admin)
    assert no_board.status_code == 422
    missing = api.client.post(url, data={"board": "chessboard:9x6:0.025"}, headers=api.admin)
    assert missing.status_code == 422


def test_the_active_calibration_is_chosen_and_kept(camera) -> None:  # noqa: ANN001
    api, camera_id = camera
    url = _calibrations(api, camera_id)
    first = api.client.post(url, json=CAMERA, headers=api.admin).json()
    second = api.client.post(f"{url}?activate=false", json={**CAMERA, "rms_px": 0.3},
                             headers=api.admin).json()
    assert first["active"] and not second["active"]
    switched = api.client.post(f"{url}/{second['id']}/activate", headers=api.admin)
    assert switched.status_code == 200 and switched.json()["active"]
    assert not api.client.get(f"{url}/{first['id']}", headers=api.viewer).json()["active"]
    refused = api.client.delete(f"{url}/{second['id']}", headers=api.admin)
    assert refused.status_code == 409 and "activate another first" in refused.json()["detail"]
    assert api.client.delete(f"{url}/{first['id']}", headers=api.admin).status_code == 204
    assert api.client.get(f"{url}/{first['id']}", headers=api.viewer).status_code == 404
    assert api.client.post(f"{url}/77/activate", headers=api.admin).status_code == 404


def test_a_login_in_the_stream_url_becomes_hidden_credentials(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    berth = api.client.post("/api/v1/berths", json={"name": "Q"}, headers=api.admin).json()
    made = api.client.post("/api/v1/cameras", json={
        "berth_id": berth["id"], "name": "cam", "stream_url": "rtsp://op:s%40cret@192.0.2.5/live"},
        headers=api.admin)
    body = made.json()
    assert made.status_code == 201 and body["stream_url"] == "rtsp://192.0.2.5/live"
    assert body["has_credentials"] and "s@cret" not in made.text
    with api.session() as session:
        login = camera_repo.get_credentials(session, body["id"])
        assert (login.username, login.password) == ("op", "s@cret")
    url = f"/api/v1/cameras/{body['id']}"
    assert api.client.delete(f"{url}/credentials", headers=api.admin).status_code == 204
    assert not api.client.get(url, headers=api.viewer).json()["has_credentials"]
    assert api.client.put(f"{url}/credentials", json={"username": "u", "password": "p"},
                          headers=api.admin).status_code == 204
    assert api.client.get(url, headers=api.viewer).json()["has_credentials"]
    not_stream = api.client.patch(url, json={"stream_url": "ftp://x/y"}, headers=api.admin)
    assert not_stream.status_code == 422 and "not a live stream URL" in not_stream.json()["detail"]


def test_camera_names_are_unique_per_berth_and_used_cameras_are_kept(camera) -> None:  # noqa: ANN001
    api, camera_id = camera
    berth_id = api.client.get(f"/api/v1/cameras/{camera_id}", headers=api.viewer).json()["berth_id"]
    twin = api.client.post("/api/v1/cameras", json={"berth_id": berth_id, "name": "cam A"},
                           headers=api.admin)
    assert twin.status_code == 409
    assert api.client.post("/api/v1/cameras", json={"berth_id": 99, "name": "x"},
                           headers=api.admin).status_code == 404
    listed = api.client.get(f"/api/v1/cameras?berth_id={berth_id}", headers=api.viewer).json()
    assert [c["id"] for c in listed["items"]] == [camera_id] and listed["total"] == 1
    with api.session() as session:
        source_id = add_source(session, berth_id=berth_id)
    with api.session() as session:  # the source's own camera is another one; use ours
        from vesselmotion.db.models import Source
        session.get(Source, source_id).camera_id = camera_id
    refused = api.client.delete(f"/api/v1/cameras/{camera_id}", headers=api.admin)
    assert refused.status_code == 409 and "delete them first" in refused.json()["detail"]
