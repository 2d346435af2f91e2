"""``vesselmotion calibrate`` on OpenCV's chessboard photographs."""

import json
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from vesselmotion.cli import main
from vesselmotion.formats.camera import read_camera
from shared_data import CHESSBOARD_DIR

DATA = CHESSBOARD_DIR
# OpenCV's published calibration of these 13 views (flags 0): see the folder's README.md.
PUBLISHED_K = np.array([[532.80992189, 0, 342.4952186], [0, 532.93346422, 233.8879292], [0, 0, 1]])


def _run(*args):
    return CliRunner().invoke(main, ["calibrate", *map(str, args)])


def test_calibrate_a_glob_writes_camera_json_and_prints_the_table(tmp_path):
    out = tmp_path / "camera.json"
    res = _run(DATA / "left[0-9]*.jpg", "--board", "chessboard:9x6:0.025", "--out", out)
    assert res.exit_code == 0, res.output
    assert "13 views used, 0 skipped" in res.output
    assert "overall RMS reprojection error 0.19" in res.output
    table = [line for line in res.output.splitlines() if line.startswith(str(DATA))]
    assert len(table) == 13 and table[0].startswith(str(DATA / "left01.jpg"))
    assert "no view has an RMS above 2 x the median" in res.output
    cam = read_camera(out)
    assert np.abs(cam.camera_matrix - PUBLISHED_K).sum() < 10
    assert cam.image_size_wh == (640, 480)
    assert abs(json.loads(out.read_text())["rms_px"] - 0.196334638034) < 0.01


def test_files_and_globs_mix_without_duplicates_and_flags_apply(tmp_path):
    out = tmp_path / "camera.json"
    res = _run(DATA / "left01.jpg", DATA / "left0[1-5].jpg", "--board", "chessboard:9x6:0.025",
               "--out", out, "--flags", "fix-aspect,zero-tangent")
    assert res.exit_code == 0, res.output
    assert "5 views used" in res.output
    cam = read_camera(out)
    assert cam.fx == cam.fy
    assert cam.dist_coeffs[2] == 0 and cam.dist_coeffs[3] == 0


def test_views_without_the_board_are_reported(tmp_path):
    res = _run(DATA / "left0[1-4].jpg", "--board", "chessboard:7x5:0.025",
               "--out", tmp_path / "c.json")
    assert res.exit_code == 2
    assert res.output.strip().splitlines()[-1].startswith("error: calibration needs the board in")
    assert not (tmp_path / "c.json").exists()


def test_bad_inputs_fail_with_one_line(tmp_path):
    cases = [
        (["--board", "chessboard:9x6"], "expected 3 ':'-separated parts"),
        (["--board", "chessboard:9x6:0.025", "--flags", "fix-all"], "unknown calibration flag"),
    ]
    for extra, fragment in cases:
        res = _run(DATA / "left01.jpg", *extra, "--out", tmp_path / "c.json")
        assert res.exit_code == 2
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0]
    res = _run(tmp_path / "nothing*.png", "--board", "chessboard:9x6:0.025",
               "--out", tmp_path / "c.json")
    assert res.exit_code == 2
    assert res.output.strip() == f"error: no image file matches '{tmp_path / 'nothing*.png'}'"
    res = _run(DATA / "left01.jpg", "--board", "chessboard:9x6:0.025",
               "--out", tmp_path / "missing" / "c.json")
    assert res.exit_code == 2 and "folder does not exist" in res.output


def test_no_images_is_a_usage_error(tmp_path):
    res = _run("--board", "chessboard:9x6:0.025", "--out", tmp_path / "c.json")
    assert res.exit_code != 0
    assert "IMAGES" in res.output
