"""vessel.json reader/writer."""

import copy
import json

import numpy as np
import pytest

from vesselmotion.errors import FormatError
from vesselmotion.formats.vessel import read_vessel, vessel_from_dict, vessel_to_dict, write_vessel_json

BRIDGE = {"a": [-0.85, 0.19, 0.26], "b": [-0.85, -0.19, 0.26], "c": [-0.60, 0.19, 0.30],
          "d": [-0.60, -0.19, 0.22]}

DOC = {
    "name": "MV Example (1:100 model)",
    "scale": 100,
    "targets": [
        {"name": "cube_fwd", "kind": "cuboid", "size": [0.08, 0.08, 0.08], "position": [0.55, 0.0, 0.10]},
        {"name": "bridge", "kind": "points", "points": BRIDGE, "mesh": "bridge.obj"},
        {"name": "tag", "kind": "aruco", "dictionary": "DICT_6X6_250", "id": 7, "size": 0.05,
         "position": [0.0, 0.0, 0.2], "rpy_deg": [0, 0, 0]},
    ],
}


def _write(tmp_path, obj):
    p = tmp_path / "vessel.json"
    p.write_text(json.dumps(obj))
    return p


def _err(tmp_path, obj):
    with pytest.raises(FormatError) as e:
        read_vessel(_write(tmp_path, obj))
    assert e.value.source == str(tmp_path / "vessel.json")
    return e.value


def test_cuboid_corners_generated_hand_worked(tmp_path):
    v = read_vessel(_write(tmp_path, DOC))
    assert v.name == DOC["name"] and v.scale == 100
    cube = v.target("cube_fwd")
    assert cube.kind == "cuboid" and len(cube.points_m) == 8
    # Bottom-face centre (0.55, 0, 0.10), L = W = H = 0.08 (formats.md's example corner).
    np.testing.assert_allclose(cube.points_m["-x-y-z"], [0.51, -0.04, 0.10], atol=1e-15)
    np.testing.assert_allclose(cube.points_m["+x+y+z"], [0.59, 0.04, 0.18], atol=1e-15)
    np.testing.assert_array_equal(cube.rpy_deg, [0, 0, 0])


def test_cuboid_rotated_hand_worked():
    # Yaw 90 deg: target x points to vessel y. Corner +x-y-z (L/2, -W/2, 0) = (0.1, -0.05, 0)
    # maps to (0.05, 0.1, 0) about the position.
    d = {"name": "m", "targets": [{"name": "c", "kind": "cuboid", "size": [0.2, 0.1, 0.3],
                                   "position": [1.0, 2.0, 3.0], "rpy_deg": [0, 0, 90]}]}
    v = vessel_from_dict(d)
    np.testing.assert_allclose(v.target("c").points_m["+x-y-z"], [1.05, 2.1, 3.0], atol=1e-15)
    np.testing.assert_allclose(v.target("c").points_m["-x+y+z"], [0.95, 1.9, 3.3], atol=1e-15)
    assert v.scale == 1.0   # default


def test_points_and_aruco(tmp_path):
    v = read_vessel(_write(tmp_path, DOC))
    bridge = v.target("bridge")
    assert bridge.kind == "points" and bridge.mesh == "bridge.obj"
    np.testing.assert_array_equal(bridge.points_array(["c"]), [[-0.60, 0.19, 0.30]])
    tag = v.target("tag")
    assert tag.dictionary == "DICT_6X6_250" and tag.marker_id == 7
    # OpenCV's order: top-left, top-right, bottom-right, bottom-left, s/2 = 0.025.
    np.testing.assert_allclose(tag.points_array(["0", "2"]), [[-0.025, 0.025, 0.2], [0.025, -0.025, 0.2]])


def test_cuboid_points_are_authoritative():
    d = copy.deepcopy(DOC)
    gen = vessel_from_dict(d).target("cube_fwd").points_m
    d["targets"][0]["points"] = {k: (p + [0.001, 0, 0]).tolist() for k, p in gen.items()}
    got = vessel_from_dict(d).target("cube_fwd").points_m
    np.testing.assert_allclose(got["-x-y-z"], [0.511, -0.04, 0.10])


def test_round_trip_keeps_points_and_extra(tmp_path):
    d = copy.deepcopy(DOC)
    d["project"] = {"basin": "B2", "operator": "x"}
    v = read_vessel(_write(tmp_path, d))
    assert v.extra == {"project": {"basin": "B2", "operator": "x"}}
    out = tmp_path / "out.json"
    write_vessel_json(out, v)
    back = read_vessel(out)
    assert back.name == v.name and back.scale == v.scale and back.extra == v.extra
    for a, b in zip(v.targets, back.targets):
        assert (a.name, a.kind, a.mesh, a.dictionary, a.marker_id) == (b.name, b.kind, b.mesh, b.dictionary,
                                                                       b.marker_id)
        assert a.point_names == b.point_names
        np.testing.assert_array_equal(a.points_array(), b.points_array())
    written = json.loads(out.read_text())
    assert written["project"] == d["project"] and len(written["targets"][0]["points"]) == 8
    assert vessel_to_dict(back) == written


def _with(target_index, **change):
    d = copy.deepcopy(DOC)
    for k, v in change.items():
        if v is None:
            d["targets"][target_index].pop(k)
        else:
            d["targets"][target_index][k] = v
    return d


@pytest.mark.parametrize("doc, field, words", [
    (_with(0, kind="sphere"), "targets[0].kind", "cuboid, points, aruco"),
    (_with(0, size=None), "targets[0].size", "required"),
    (_with(0, size=[0.08, 0.08]), "targets[0].size", "3 numbers, got 2"),
    (_with(0, size=[0.08, 0.0, 0.08]), "targets[0].size", "> 0"),
    (_with(0, position=[0, "a", 0]), "targets[0].position[1]", "a number"),
    (_with(0, points={"+x+y+z": [0, 0, 0]}), "targets[0].points", "missing: -x-y-z"),
    (_with(0, points={"top": [0, 0, 0]}), "targets[0].points", "unknown: top"),
    (_with(1, points={"a": [0, 0, 0], "b": [1, 0, 0], "c": [0, 1, 0]}), "targets[1].points",
     "at least 4 points, got 3"),
    (_with(1, points={**BRIDGE, "e": [0, 0]}), "targets[1].points.e", "3 numbers, got 2"),
    (_with(1, points=None), "targets[1].points", "required"),
    (_with(1, mesh=3), "targets[1].mesh", "string"),
    (_with(1, edges=[]), "targets[1].edges", "non-empty list"),
    (_with(1, edges=[["a", "z"]]), "targets[1].edges[0]", "2 different names"),
    (_with(1, edges=[["a", "a"]]), "targets[1].edges[0]", "2 different names"),
    (_with(1, edges=[["a", "b", "c"]]), "targets[1].edges[0]", "2 different names"),
    (_with(1, edges=[["a", "b"], ["b", "a"]]), "targets[1].edges[1]", "each edge once"),
    (_with(1, name="cube_fwd"), "targets[1].name", "unique"),
    (_with(2, dictionary="DICT_9X9_1"), "targets[2].dictionary", "DICT_6X6_250"),
    (_with(2, id=250), "targets[2].id", "below 250"),
    (_with(2, id=-1), "targets[2].id", ">= 0"),
    (_with(2, size=[0.05]), "targets[2].size", "a number"),
    (_with(0, name=""), "targets[0].name", "non-empty string"),
    ({**DOC, "targets": []}, "targets", "non-empty list"),
    ({**DOC, "targets": ["cube"]}, "targets[0]", "an object"),
    ({**DOC, "scale": 0}, "scale", "> 0"),
    ({k: v for k, v in DOC.items() if k != "name"}, "name", "required"),
    ({"name": "x"}, "targets", "required"),
])
def test_errors_name_file_and_field(tmp_path, doc, field, words):
    err = _err(tmp_path, doc)
    assert err.field == field
    assert words in err.expected


def test_missing_file_and_empty_object(tmp_path):
    with pytest.raises(FormatError, match="file not found"):
        read_vessel(tmp_path / "absent.json")
    assert _err(tmp_path, {}).field == "name"


def test_declared_edges_are_read_and_written_back(tmp_path):
    d = _with(1, edges=[["a", "b"], ["c", "d"]])
    v = read_vessel(_write(tmp_path, d))
    bridge = v.target("bridge")
    assert bridge.line_edges == (("a", "b"), ("c", "d"))
    # The declared edges are the ones measured (not those of the faces).
    assert bridge.edges == (("a", "b"), ("c", "d"))
    out = tmp_path / "out.json"
    write_vessel_json(out, v)
    assert json.loads(out.read_text())["targets"][1]["edges"] == [["a", "b"], ["c", "d"]]
    assert read_vessel(out).target("bridge").line_edges == bridge.line_edges
    # Without them nothing is written.
    assert "edges" not in vessel_to_dict(read_vessel(_write(tmp_path, DOC)))["targets"][1]
