"""The analysis inputs: reference CSV, tide levels CSV and the verification pairs file."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest

from vesselmotion.errors import FormatError
from vesselmotion.formats.levels import parse_levels
from vesselmotion.formats.reference import ReferenceOptions, parse_reference, read_reference
from vesselmotion.formats.verification_pairs import parse_pairs


def test_reference_units_signs_and_subset() -> None:
    text = ("# length_unit: mm\n# signs: sway=-1\n# scale: model\n# model_scale: 50\n# system: Qualisys\n"
            "time,heave,sway,roll_rad,marker_residual\n0.0,1.5,2,0.01,0.3\n0.01,,3,0.02,0.2\n")
    ref = parse_reference(text, "ref.csv")
    assert ref.dofs == ("sway", "heave", "roll")
    assert ref.motions[0, 1:4] == pytest.approx([-0.002, 0.0015, math.degrees(0.01)])
    assert math.isnan(ref.motions[1, 2]) and np.all(np.isnan(ref.motions[:, [0, 4, 5]]))
    assert (ref.scale, ref.model_scale) == ("model", 50.0)
    assert ref.meta == {"system": "Qualisys", "ignored_columns": ["marker_residual"]}


def test_reference_options_fill_in_and_may_not_contradict() -> None:
    text = "t;surge;yaw\n0;10;1\n1;20;2\n"  # semicolons, no header settings
    ref = parse_reference(text, "r.csv", ReferenceOptions(length_unit="cm", time_unit="ms",
                                                          signs={"yaw": -1}))
    assert ref.t_s == pytest.approx([0.0, 0.001])
    assert ref.motions[:, 0] == pytest.approx([0.1, 0.2]) and ref.motions[:, 5] == pytest.approx([-1, -2])
    with pytest.raises(FormatError, match="header says 'mm' but the option says 'm'"):
        parse_reference("# length_unit: mm\nt,heave\n0,1\n1,2\n", "r.csv", ReferenceOptions(length_unit="m"))


@pytest.mark.parametrize("text, where", [
    ("t,heave\n0,1\n0.1,abc\n", "r.csv: line 3 column heave: a number or empty, got 'abc'"),
    ("t,heave\n0,1\n0,2\n", "r.csv: line 3 column t: a time after the previous row's 0"),
    ("t,heave\n0,1\n1,2,3\n", "r.csv: line 3: 2 fields as in the header, got 3"),
    ("foo,heave\n0,1\n", "r.csv: line 1 (header): exactly one time column"),
    ("t,marker\n0,1\n1,2\n", "r.csv: line 1 (header): at least one DOF column"),
    ("# angle_unit: grad\nt,roll\n0,1\n1,2\n", "r.csv: line 1 (angle_unit): one of deg, rad, got 'grad'"),
    ("t,heave_ft\n0,1\n1,2\n", "r.csv: line 1 (header) column heave_ft: a heave unit among m, cm, mm"),
    ("t,heave\n0,inf\n1,2\n", "r.csv: line 2 column heave: a finite number"),
    ("# signs: heave=2\nt,heave\n0,1\n1,2\n", "r.csv: line 1 (signs): DOF=+1 or DOF=-1"),
])
def test_reference_errors_name_file_line_and_column(text: str, where: str) -> None:
    with pytest.raises(FormatError) as err:
        parse_reference(text, "r.csv")
    assert str(err.value).startswith(where)


def test_reference_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "ref.csv"
    path.write_text("t,pitch\n0,0.5\n1,0.6\n")
    assert read_reference(path).source == str(path)
    stream = io.BytesIO(b"t,pitch\n0,\xff\n")
    stream.name = "up.csv"
    with pytest.raises(FormatError, match="up.csv: UTF-8"):
        read_reference(stream)


def test_levels() -> None:
    t, level = parse_levels("# datum: CD\nt,level\n0,1.5\n600,1.62\n", "tide.csv")
    assert t.tolist() == [0.0, 600.0] and level.tolist() == [1.5, 1.62]
    t, _ = parse_levels("time,tide\n2024-05-01T10:00:00Z,1\n2024-05-01T10:10:00+00:00,2\n")
    assert t[1] - t[0] == 600.0 and t[0] == 1714557600.0
    with pytest.raises(FormatError, match="line 3 column time: a time with its UTC offset"):
        parse_levels("time,level\n2024-05-01T10:00:00Z,1\n2024-05-01T10:10:00,2\n", "tide.csv")
    with pytest.raises(FormatError, match="tide.csv: line 3: a time after"):
        parse_levels("t,level\n10,1\n5,2\n", "tide.csv")


def test_pairs(tmp_path: Path) -> None:
    text = ("# length_unit: mm\n# scale: 100\nmotions,start_s,end_s,surge,heave,roll\n"
            "static/surge10.csv,,,10,,\nrun.csv,12,18,,-50,15\n")
    pairs = parse_pairs(text, "pairs.csv", tmp_path)
    assert pairs.scale == 100.0
    first, second = pairs.rows
    assert first.motions == tmp_path / "static" / "surge10.csv" and first.known == {"surge": 0.010}
    assert (first.start_s, first.end_s) == (None, None)
    assert second.known == {"heave": -0.050, "roll": 15.0} and (second.start_s, second.end_s) == (12.0, 18.0)
    assert second.line == 5
    for bad, msg in (("a.csv,,,0,,\n", "line 4 column surge: a non-zero known displacement"),
                     ("a.csv,,,,,\n", "line 4: at least one known displacement"),
                     ("a.csv,5,4,1,,\n", "line 4 column end_s: an end after the start")):
        with pytest.raises(FormatError, match=msg):
            parse_pairs("# length_unit: mm\nmotions,start_s,end_s,surge,heave,roll\n\n" + bad, "p.csv")
