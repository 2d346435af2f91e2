"""/api/v1/vessels: vessel.json with the meshes it names; a stored vessel keeps its mesh
faces, so the service measures a superstructure by its edges instead of by KLT."""

from __future__ import annotations

import copy
import json
from itertools import product

import numpy as np
import pytest
from resources_support import add_source, resource_api  # noqa: F401

from vesselmotion.db.repositories import vessels as vessel_repo
from vesselmotion.formats.vessel import vessel_from_dict
from vesselmotion.workers.job_runner import JobConfig

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

URL = "/api/v1/vessels"
CAMERA = {"image_size": [640, 480], "camera_matrix": [[500, 0, 320], [0, 500, 240], [0, 0, 1]],
          "dist_coeffs": [0, 0, 0, 0, 0]}
# A 0.4 x 0.3 x 0.2 m bridge block: corners named c0..c7 (x, y, z signs), six faces.
CORNERS = {f"c{i}": [x, y, z] for i, (x, y, z) in
           enumerate(product((-1.0, -0.6), (-0.15, 0.15), (0.3, 0.5)))}
FACES_1BASED = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
OBJ = "".join(f"v {x} {y} {z}\n" for x, y, z in CORNERS.values()) + \
      "".join("f " + " ".join(map(str, f)) + "\n" for f in FACES_1BASED)
VESSEL = {"name": "MV Test (1:50)", "scale": 50, "targets": [
    {"name": "cube_fwd", "kind": "cuboid", "size": [0.08, 0.08, 0.08], "position": [0.5, 0, 0.1]},
    {"name": "bridge", "kind": "points", "mesh": "meshes/bridge.obj", "points": CORNERS}]}
EXPECTED_FACES = [[f"c{i - 1}" for i in face] for face in FACES_1BASED]


def _post(api, vessel: dict, meshes: dict[str, str] | None = None):  # noqa: ANN001, ANN202
    if meshes is None:
        return api.client.post(URL, json=vessel, headers=api.admin)
    files = [("file", ("vessel.json", json.dumps(vessel).encode()))]
    files += [("mesh", (name, text.encode())) for name, text in meshes.items()]
    return api.client.post(URL, files=files, headers=api.admin)


def _bridge(body: dict) -> dict:
    return next(t for t in body["targets"] if t["name"] == "bridge")


def test_a_vessel_uploaded_with_its_mesh_keeps_the_faces_for_the_service(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    made = _post(api, VESSEL, {"bridge.obj": OBJ})
    assert made.status_code == 201, made.text
    body = made.json()
    assert body["scale"] == 50 and body["warnings"] == []
    bridge = _bridge(body)
    assert (bridge["mesh_stored"], bridge["n_faces"], bridge["measured_by"]) == (True, 6, "edges")
    assert body["document"]["targets"][1]["faces"] == EXPECTED_FACES
    # A job snapshots the stored document; its engine sees the faces, hence the edges.
    with api.session() as session:
        stored = vessel_repo.get_vessel(session, body["id"]).vessel_json
    engine = JobConfig(video_path="x.mp4", fps=25.0, camera=CAMERA, vessel=stored).engine()
    target = engine.vessel.target("bridge")
    assert [list(f) for f in target.faces] == EXPECTED_FACES and len(target.edges) == 12
    mesh = api.client.get(f"{URL}/{body['id']}/targets/{bridge['id']}/mesh", headers=api.viewer)
    assert mesh.status_code == 200 and mesh.content == OBJ.encode()


def test_declared_edges_are_measured_by_edges_and_reach_the_engine(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    vessel = copy.deepcopy(VESSEL)
    vessel["targets"][1].pop("mesh")
    vessel["targets"][1]["edges"] = [["c0", "c4"], ["c4", "c6"]]
    made = _post(api, vessel)
    assert made.status_code == 201, made.text
    assert _bridge(made.json())["measured_by"] == "edges"
    with api.session() as session:
        stored = vessel_repo.get_vessel(session, made.json()["id"]).vessel_json
    engine = JobConfig(video_path="x.mp4", fps=25.0, camera=CAMERA, vessel=stored).engine()
    assert engine.vessel.target("bridge").line_edges == (("c0", "c4"), ("c4", "c6"))
    # A malformed edge is refused with the field named.
    vessel["targets"][1]["edges"] = [["c0", "nowhere"]]
    bad = _post(api, vessel)
    assert bad.status_code == 422 and "targets[1].edges[0]" in bad.text, bad.text


def test_a_mesh_sent_later_turns_klt_into_edges(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    made = _post(api, VESSEL)
    assert made.status_code == 201
    body = made.json()
    assert "meshes/bridge.obj" in body["warnings"][0] or "bridge.obj" in body["warnings"][0]
    bridge = _bridge(body)
    assert (bridge["mesh_stored"], bridge["measured_by"]) == (False, "klt")
    url = f"{URL}/{body['id']}/targets/{bridge['id']}/mesh"
    assert api.client.get(url, headers=api.viewer).status_code == 404
    sent = api.client.put(url, files={"file": ("bridge.obj", OBJ.encode())}, headers=api.admin)
    assert sent.status_code == 200, sent.text
    assert (sent.json()["measured_by"], sent.json()["n_faces"]) == ("edges", 6)
    doc = api.client.get(f"{URL}/{body['id']}", headers=api.viewer).json()["document"]
    assert vessel_from_dict(doc).target("bridge").faces is not None


def _moved(dx: float) -> str:
    return "".join(f"v {x + dx} {y} {z}\n" for x, y, z in CORNERS.values()) + OBJ[OBJ.index("f "):]


def test_faces_off_the_points_are_left_out_with_a_warning(resource_api) -> None:  # noqa: ANN001, F811
    one_off = OBJ.replace("v -1.0 -0.15 0.3", "v -1.5 -0.15 0.3")  # c0 moved: 3 faces use it
    body = _post(resource_api, VESSEL, {"bridge.obj": one_off}).json()
    assert _bridge(body)["n_faces"] == 3
    assert "3 of its 6 faces have a vertex that is not one of target 'bridge'" in body["warnings"][0]


@pytest.mark.parametrize(("meshes", "status", "words"), [
    ({"bridge.obj": _moved(1.0)}, 422, "targets[1].mesh"),
    ({"bridge.obj": OBJ, "other.obj": OBJ}, 422, "named by no points target"),
    ({"bridge.obj": "not a mesh"}, 422, "targets[1].mesh"),
])
def test_a_mesh_that_does_not_fit_is_refused(resource_api, meshes, status, words) -> None:  # noqa: ANN001, F811
    answer = _post(resource_api, VESSEL, meshes)
    assert answer.status_code == status and words in answer.json()["detail"], answer.text
    with resource_api.session() as session:
        assert vessel_repo.list_vessels(session) == []


def test_a_mesh_needs_a_points_target_and_a_mesh_file(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    body = _post(api, VESSEL).json()
    cube = next(t for t in body["targets"] if t["name"] == "cube_fwd")
    url = f"{URL}/{body['id']}/targets"
    on_cube = api.client.put(f"{url}/{cube['id']}/mesh", files={"file": ("b.obj", OBJ)},
                             headers=api.admin)
    assert on_cube.status_code == 422 and "only a points target" in on_cube.json()["detail"]
    wrong = api.client.put(f"{url}/{_bridge(body)['id']}/mesh", files={"file": ("b.stl", OBJ)},
                           headers=api.admin)
    assert wrong.status_code == 415
    assert api.client.put(f"{url}/999/mesh", files={"file": ("b.obj", OBJ)},
                          headers=api.admin).status_code == 404


@pytest.mark.parametrize(("change", "field"), [
    (lambda v: v["targets"][0].update(size=[0.08, -1, 0.08]), "targets[0].size"),
    (lambda v: v.pop("targets"), "targets"),
    (lambda v: v["targets"][1].update(faces=[["c0", "c1", "nope"]]), "targets[1].faces[0]"),
    (lambda v: v.update(scale=0), "scale"),
])
def test_a_malformed_vessel_json_names_the_field(resource_api, change, field) -> None:  # noqa: ANN001, F811
    vessel = copy.deepcopy(VESSEL)
    change(vessel)
    answer = _post(resource_api, vessel)
    assert answer.status_code == 422 and field in answer.json()["detail"], answer.text


def test_bodies_of_the_wrong_kind_are_refused(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    text_body = api.client.post(URL, content=b"{}", headers={**api.admin, "Content-Type": "text/plain"})
    assert text_body.status_code == 415
    not_json = api.client.post(URL, content=b"{oops", headers={**api.admin,
                                                               "Content-Type": "application/json"})
    assert not_json.status_code == 422 and "valid JSON" in not_json.json()["detail"]
    no_file = api.client.post(URL, files={"mesh": ("bridge.obj", OBJ)}, headers=api.admin)
    assert no_file.status_code == 422 and "'file'" in no_file.json()["detail"]


def test_names_are_unique_and_measured_vessels_are_kept(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    body = _post(api, VESSEL, {"bridge.obj": OBJ}).json()
    assert _post(api, VESSEL).status_code == 409
    other = _post(api, {**VESSEL, "name": "MV Other"}).json()
    page = api.client.get(f"{URL}?sort=-name", headers=api.viewer).json()
    assert [v["name"] for v in page["items"]] == ["MV Test (1:50)", "MV Other"]
    with api.session() as session:
        source_id = add_source(session)
        from vesselmotion.db.models import Source
        session.get(Source, source_id).vessel_id = body["id"]
    refused = api.client.delete(f"{URL}/{body['id']}", headers=api.admin)
    assert refused.status_code == 409 and "measured by 1 source(s)" in refused.json()["detail"]
    assert api.client.delete(f"{URL}/{other['id']}", headers=api.admin).status_code == 204
    assert api.client.get(f"{URL}/{other['id']}", headers=api.viewer).status_code == 404
    targets = api.client.get(f"{URL}/{body['id']}/targets", headers=api.viewer).json()
    assert [t["name"] for t in targets] == ["cube_fwd", "bridge"]
    one = api.client.get(f"{URL}/{body['id']}/targets/{targets[1]['id']}", headers=api.viewer)
    assert one.json()["points"] == CORNERS


def test_deleting_a_vessel_removes_its_mesh_files(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    body = _post(api, VESSEL, {"bridge.obj": OBJ}).json()
    folder = api.app.state.settings.data_dir / "vessels" / str(body["id"])
    assert list(folder.iterdir())
    assert api.client.delete(f"{URL}/{body['id']}", headers=api.admin).status_code == 204
    assert not folder.exists()


def _cli_motions(small_clip, out) -> object:  # noqa: ANN001
    from click.testing import CliRunner

    from vesselmotion.cli import main
    from vesselmotion.formats.motions import read_motions

    result = CliRunner().invoke(main, [
        "process", str(small_clip.video), "--camera", str(small_clip.camera), "--vessel",
        str(small_clip.vessel), "--seed", str(small_clip.seed), "--out", str(out), "--quiet"],
        catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return read_motions(out)


def _service_motions(api, small_clip, ids: dict, vessel_id: int):  # noqa: ANN001, ANN202
    """Upload the clip as a recording of ``vessel_id``, run its job, read the samples."""
    from auth_support import api_key_headers

    from vesselmotion.db.repositories.samples import samples_in_range
    from vesselmotion.workers.job_runner import run_job

    fields = {**ids, "vessel_id": vessel_id, "seed": small_clip.seed.read_text()}
    with small_clip.video.open("rb") as video:
        accepted = api.client.post("/api/v1/recordings", data=fields,
                                   files={"file": ("video.mp4", video, "video/mp4")},
                                   headers=api_key_headers(api.app, "operator"))
    assert accepted.status_code == 202, accepted.text
    run_job(api.app.state.sessions, accepted.json()["job_id"], "w1")
    with api.session() as session:
        return samples_in_range(session, accepted.json()["source_id"])


@pytest.mark.slow
def test_the_service_measures_an_uploaded_superstructure_as_the_cli_does(  # noqa: ANN001, F811
        resource_api, small_clip, tmp_path) -> None:
    """The CLI reads bridge.obj beside vessel.json; the service gets it by upload: the same
    motions. Without the mesh the bridge is followed by KLT and the motions differ."""
    api = resource_api
    cli = _cli_motions(small_clip, tmp_path / "cli.csv")
    vessel_doc = json.loads(small_clip.vessel.read_text())
    meshes = {}
    for target in vessel_doc["targets"]:
        target.pop("faces", None)  # as a vessel.json written by hand: the mesh gives them
        if target.get("mesh"):
            meshes[target["mesh"]] = (small_clip.folder / target["mesh"]).read_text()
    assert meshes, "the clip's vessel names no mesh"
    berth = api.client.post("/api/v1/berths", json={"name": "Lab"}, headers=api.admin).json()
    camera = api.client.post("/api/v1/cameras", json={"berth_id": berth["id"], "name": "c"},
                             headers=api.admin).json()
    api.client.post(f"/api/v1/cameras/{camera['id']}/calibrations",
                    json=json.loads(small_clip.camera.read_text()), headers=api.admin)
    ids = {"berth_id": berth["id"], "camera_id": camera["id"]}
    meshed = _post(api, vessel_doc, meshes).json()
    assert all(t["measured_by"] == "edges" for t in meshed["targets"]), meshed["targets"]
    bare = _post(api, {**vessel_doc, "name": "without its mesh"}).json()
    with_mesh = _service_motions(api, small_clip, ids, meshed["id"])
    assert with_mesh.status == cli.status
    assert float(np.nanmax(np.abs(with_mesh.motions - cli.motions))) < 1e-6
    without = _service_motions(api, small_clip, ids, bare["id"])
    assert float(np.nanmax(np.abs(without.motions - cli.motions))) > 1e-4
