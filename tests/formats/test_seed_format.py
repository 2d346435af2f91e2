"""seed.json reader/writer."""

import json

import numpy as np
import pytest

from vesselmotion.errors import FormatError
from vesselmotion.formats.seed import Seed, read_seed, seed_from_dict, seed_to_dict, write_seed_json
from vesselmotion.formats.vessel import vessel_from_dict

VESSEL = vessel_from_dict({"name": "m", "targets": [
    {"name": "cube_fwd", "kind": "cuboid", "size": [0.08, 0.08, 0.08], "position": [0.55, 0, 0.1]},
    {"name": "bridge", "kind": "points", "points": {"a": [0, 0, 0], "b": [1, 0, 0], "c": [0, 1, 0],
                                                    "d": [0, 0, 1]}},
]})

DOC = {"frame": 0, "targets": {"cube_fwd": {"-x-y+z": [1116.2, 547.0], "+x+y+z": [1171.4, 538.5]}}}


def _write(tmp_path, obj):
    p = tmp_path / "seed.json"
    p.write_text(json.dumps(obj))
    return p


def test_reads_formats_md_example(tmp_path):
    s = read_seed(_write(tmp_path, DOC), VESSEL)
    assert s.frame == 0 and s.n_points == 2
    np.testing.assert_array_equal(s.targets["cube_fwd"]["+x+y+z"], [1171.4, 538.5])
    assert s.xy_px("bridge") == {}


def test_round_trip(tmp_path):
    s = Seed(frame=12, targets={"cube_fwd": {"-x-y-z": np.array([1.25, 2.5])}, "bridge": {"a": [3.0, 4.0]}})
    p = tmp_path / "out.json"
    write_seed_json(p, s)
    back = read_seed(p, VESSEL)
    assert back.frame == 12
    assert seed_to_dict(back) == {"frame": 12, "targets": {"cube_fwd": {"-x-y-z": [1.25, 2.5]},
                                                           "bridge": {"a": [3.0, 4.0]}}}


def test_unknown_target_lists_valid_ones(tmp_path):
    with pytest.raises(FormatError) as e:
        read_seed(_write(tmp_path, {"frame": 0, "targets": {"cube_aft": {"-x-y-z": [1, 2]}}}), VESSEL)
    assert e.value.source == str(tmp_path / "seed.json") and e.value.field == "targets.cube_aft"
    assert "cube_fwd, bridge" in e.value.expected and "'cube_aft' is unknown" in e.value.expected


def test_unknown_point_lists_valid_ones(tmp_path):
    with pytest.raises(FormatError) as e:
        read_seed(_write(tmp_path, {"frame": 0, "targets": {"bridge": {"e": [1, 2]}}}), VESSEL)
    assert e.value.field == "targets.bridge.e" and "a, b, c, d" in e.value.expected
    # Without a vessel any names are accepted.
    assert read_seed(_write(tmp_path, {"frame": 0, "targets": {"bridge": {"e": [1, 2]}}})).n_points == 1


@pytest.mark.parametrize("doc, field, words", [
    ({"targets": DOC["targets"]}, "frame", "required"),
    ({"frame": -1, "targets": DOC["targets"]}, "frame", ">= 0"),
    ({"frame": 1.5, "targets": DOC["targets"]}, "frame", "integer"),
    ({"frame": 0}, "targets", "required"),
    ({"frame": 0, "targets": []}, "targets", "an object"),
    ({"frame": 0, "targets": {"cube_fwd": [1, 2]}}, "targets.cube_fwd", "an object"),
    ({"frame": 0, "targets": {"cube_fwd": {"-x-y-z": [1, 2, 3]}}}, "targets.cube_fwd.-x-y-z", "2 numbers, got 3"),
    ({"frame": 0, "targets": {"cube_fwd": {"-x-y-z": [1, None]}}}, "targets.cube_fwd.-x-y-z[1]", "a number"),
    ({"frame": 0, "targets": {}}, "targets", "at least one point"),
    ({"frame": 0, "targets": {"cube_fwd": {}}}, "targets", "at least one point"),
])
def test_errors(tmp_path, doc, field, words):
    with pytest.raises(FormatError) as e:
        read_seed(_write(tmp_path, doc))
    assert e.value.source.endswith("seed.json") and e.value.field == field and words in e.value.expected


def test_missing_file_and_dataclass_checks(tmp_path):
    with pytest.raises(FormatError, match="file not found"):
        read_seed(tmp_path / "none.json")
    with pytest.raises(ValueError, match="2 finite"):
        Seed(frame=0, targets={"t": {"p": [np.nan, 1.0]}})
    with pytest.raises(ValueError, match="at least one point"):
        Seed(frame=0, targets={})
    assert seed_from_dict({"frame": 3.0, "targets": {"t": {"p": [1, 2]}}}).frame == 3
