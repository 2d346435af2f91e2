"""Motions file (CSV / JSON) writer and reader."""

import io
import json
import math

import numpy as np
import pytest

from vesselmotion.errors import FormatError
from vesselmotion.formats.motions import CSV_COLUMNS, motions_to_csv_lines, read_motions, write_motions
from vesselmotion.motion.series import MotionSeries

HEADER = "t,frame,surge,sway,heave,roll,pitch,yaw,rms_px,n_points,status"


def _series(meta=None):
    return MotionSeries(
        t_s=np.array([0.0, 0.04, 0.0801]),
        frame=np.array([0, 1, 2]),
        motions=np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                          [np.nan] * 6,
                          [0.00021, -0.0123456789, 1.5, -2.25, 0.0001, 179.9999999]]),
        rms_px=np.array([0.08, np.nan, 0.123456]),
        n_points=np.array([14, 0, 12]),
        status=("ok", "lost", "ok"),
        meta=meta if meta is not None else {"scale": "model"},
    )


def test_csv_exact_text(tmp_path):
    p = tmp_path / "m.csv"
    write_motions(p, _series())
    assert p.read_text() == (
        "# scale: model\n"
        f"{HEADER}\n"
        "0.0000,0,0.0,0.0,0.0,0.0,0.0,0.0,0.08,14,ok\n"
        "0.0400,1,,,,,,,,0,lost\n"
        "0.0801,2,0.00021,-0.012345679,1.5,-2.25,0.0001,179.9999999,0.1235,12,ok\n"
    )


def test_missing_measurement_row_is_empty_even_with_stale_values():
    s = _series()
    m = s.motions.copy()
    m[1] = 1.0                                  # status says lost: values must not be written
    s2 = MotionSeries(s.t_s, s.frame, m, np.array([0.1, 0.5, 0.1]), s.n_points, s.status, {})
    lines = list(motions_to_csv_lines(s2))
    assert lines[0] == HEADER + "\n"
    assert lines[2] == "0.0400,1,,,,,,,,0,lost\n"


def test_csv_round_trip_precision(tmp_path):
    rng = np.random.default_rng(3)
    n = 500
    m = np.column_stack([rng.uniform(-0.05, 0.05, (n, 3)), rng.uniform(-30, 30, (n, 3))])
    t = np.cumsum(rng.uniform(0.03, 0.05, n))
    status = tuple("ok" if i % 7 else "occluded" for i in range(n))
    m[[i for i in range(n) if i % 7 == 0]] = np.nan
    s = MotionSeries(t, np.arange(n), m, rng.uniform(0, 1, n), rng.integers(4, 20, n), status, {"scale": "model"})
    p = tmp_path / "m.csv"
    write_motions(p, s)
    back = read_motions(p)
    assert back.status == status and np.array_equal(back.frame, s.frame)
    assert np.max(np.abs(back.t_s - t)) <= 5e-7
    ok = back.ok
    assert np.isnan(back.motions[~ok]).all() and np.isnan(back.rms_px[~ok]).all()
    assert np.max(np.abs(back.motions[ok, :3] - m[ok, :3])) <= 5e-10       # metres: 1 nm
    assert np.max(np.abs(back.motions[ok, 3:] - m[ok, 3:])) <= 5e-8        # degrees: 1e-7
    assert np.array_equal(back.n_points, s.n_points)
    assert back.meta == {"scale": "model"}


def test_prototype_header_and_extra_comments(tmp_path):
    s = _series(meta={"scale": "prototype (1:100 Froude)"})
    buf = io.StringIO()
    write_motions(buf, s, header_comments={"video": "run_12.mp4", "fps": 25.0})
    text = buf.getvalue()
    assert text.startswith("# scale: prototype (1:100 Froude)\n# video: run_12.mp4\n# fps: 25.0\n" + HEADER)
    back = read_motions(io.StringIO(text))
    assert back.meta == {"scale": "prototype (1:100 Froude)", "video": "run_12.mp4", "fps": "25.0"}


def test_json_round_trip(tmp_path):
    p = tmp_path / "m.json"
    write_motions(p, _series(), fmt="json", header_comments={"fps": 25.0})
    d = json.loads(p.read_text())
    assert d["meta"] == {"scale": "model", "fps": 25.0}
    assert d["surge"] == [0.0, None, 0.00021] and d["rms_px"][1] is None and d["status"][1] == "lost"
    assert set(CSV_COLUMNS) <= set(d)
    back = read_motions(p)
    s = _series()
    np.testing.assert_array_equal(back.motions, s.motions)      # full precision, NaN where missing
    np.testing.assert_array_equal(back.t_s, s.t_s)
    assert back.status == s.status and back.meta["fps"] == 25.0


def test_empty_series_both_formats(tmp_path):
    empty = MotionSeries(np.empty(0), np.empty(0), np.empty((0, 6)), np.empty(0), np.empty(0), (), {})
    p = tmp_path / "e.csv"
    write_motions(p, empty)
    assert p.read_text() == HEADER + "\n"
    assert len(read_motions(p)) == 0
    q = tmp_path / "e.json"
    write_motions(q, empty, fmt="json")
    back = read_motions(q)
    assert len(back) == 0 and back.motions.shape == (0, 6)


def test_negative_zero_and_status_quoting():
    s = MotionSeries([1.5], [7], [[-1e-12, 0, 0, -1e-9, 0, 0]], [0.1], [8], ("bad, really",), {})
    line = list(motions_to_csv_lines(s))[1]
    assert line == '1.5000,7,,,,,,,,8,"bad, really"\n'
    s = MotionSeries([1.5], [7], [[-1e-12, 0, 0, -1e-9, 0, 0]], [0.1], [8], ("ok",), {})
    assert list(motions_to_csv_lines(s))[1] == "1.5000,7,0.0,0.0,0.0,0.0,0.0,0.0,0.1,8,ok\n"
    assert read_motions(io.StringIO(HEADER + '\n1,7,,,,,,,,8,"bad, really"\n')).status == ("bad, really",)


def test_bad_fmt_and_bad_meta():
    with pytest.raises(ValueError, match="fmt"):
        write_motions(io.StringIO(), _series(), fmt="xlsx")
    with pytest.raises(ValueError, match="one line"):
        list(motions_to_csv_lines(_series(meta={"note": "two\nlines"})))


def _read_text(tmp_path, text, name="m.csv"):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(FormatError) as e:
        read_motions(p)
    assert e.value.source == str(p)
    return e.value


@pytest.mark.parametrize("text, field, words", [
    ("", "header", "has none"),
    ("# only: comments\n", "header", "has none"),
    ("t,frame,surge,sway,heave,roll,pitch,rms_px,n_points,status\n", "line 1 (header)", "missing: yaw"),
    (HEADER + ",t\n", "line 1 (header)", "repeated: t"),
    (HEADER + "\n0.0,0,0,0,0,0,0,0,0.1,8\n", "line 2", "11 comma-separated fields"),
    (HEADER + "\n\n0.0,0,abc,0,0,0,0,0,0.1,8,ok\n", "line 3 column surge", "a number or empty, got 'abc'"),
    (HEADER + "\n0.0,0,nan,0,0,0,0,0,0.1,8,ok\n", "line 2 column surge", "leave it empty"),
    (HEADER + "\n,0,0,0,0,0,0,0,0.1,8,ok\n", "line 2 column t", "empty field"),
    (HEADER + "\n0.0,0.5,0,0,0,0,0,0,0.1,8,ok\n", "line 2 column frame", "an integer"),
    (HEADER + "\n0.0,0,0,0,0,0,0,0,0.1,x,ok\n", "line 2 column n_points", "an integer"),
    (HEADER + "\n0.0,0,0,0,0,0,0,0,0.1,8,\n", "line 2 column status", "empty field"),
])
def test_csv_errors_name_line_and_column(tmp_path, text, field, words):
    err = _read_text(tmp_path, text)
    assert err.field == field and words in err.expected


def test_csv_reader_accepts_reordered_and_extra_columns(tmp_path):
    text = "# a: b\nstatus,t,frame,surge,sway,heave,roll,pitch,yaw,rms_px,n_points,extra\n" \
           "ok,0.5,3,0.1,,,,,,,,whatever\r\n"
    p = tmp_path / "r.csv"
    p.write_text(text)
    s = read_motions(p)
    assert s.t_s[0] == 0.5 and s.frame[0] == 3 and s.motions[0, 0] == 0.1
    assert math.isnan(s.motions[0, 1]) and s.n_points[0] == 0 and s.meta == {"a": "b"}


@pytest.mark.parametrize("doc, field, words", [
    ({"frame": []}, "t", "missing"),
    ({"t": [0.0], "frame": [0], "surge": [0], "sway": [0], "heave": [0], "roll": [0], "pitch": [0],
      "yaw": [0, 1], "rms_px": [None], "n_points": [1], "status": ["ok"]}, "yaw", "1 values"),
    ({"t": [None]}, "t[0]", "finite number"),
    ({"t": [0.0], "frame": [0.5]}, "frame[0]", "integer"),
    ({"t": [0.0], "frame": [0], "surge": [0], "sway": [0], "heave": [0], "roll": [0], "pitch": [0],
      "yaw": [0], "rms_px": [None], "n_points": [1], "status": [""]}, "status[0]", "a reason"),
    ({"t": [], "frame": [], "surge": [], "sway": [], "heave": [], "roll": [], "pitch": [], "yaw": [],
      "rms_px": [], "n_points": [], "status": [], "meta": []}, "meta", "an object"),
])
def test_json_errors(tmp_path, doc, field, words):
    err = _read_text(tmp_path, json.dumps(doc), name="m.json")
    assert err.field == field and words in err.expected


def test_missing_file(tmp_path):
    with pytest.raises(FormatError, match="file not found"):
        read_motions(tmp_path / "none.csv")
