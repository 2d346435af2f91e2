"""``vesselmotion synth``: a tiny clip, static images, and one-line errors."""

import cv2
import numpy as np
from click.testing import CliRunner

from vesselmotion.cli import main
from vesselmotion.formats.motions import read_motions


def _run(*args):
    return CliRunner().invoke(main, ["synth", *args])


def test_synth_writes_a_clip_and_says_what_it_wrote(tmp_path):
    res = _run(str(tmp_path), "--duration", "0.2", "--resolution", "160x90", "--seed", "2", "--no-glints")
    assert res.exit_code == 0, res.output
    assert "wrote 5 frames 160x90 at 25 fps" in res.output
    for name in ("video.mp4", "camera.json", "vessel.json", "seed.json", "truth.csv", "truth_points.npz"):
        assert (tmp_path / name).is_file()
    assert len(read_motions(tmp_path / "truth.csv")) == 5


def test_synth_static_renders_one_image_per_pose(tmp_path):
    poses = tmp_path / "poses.csv"
    poses.write_text("surge,sway,heave,roll,pitch,yaw\n0,0,0,0,0,0\n0.1,0,0,0,0,30\n")
    res = _run(str(tmp_path / "out"), "--static", str(poses), "--scene", "cube", "--resolution", "160x90")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (tmp_path / "out").glob("image_*.png")) == ["image_0000.png", "image_0001.png"]
    np.testing.assert_allclose(read_motions(tmp_path / "out" / "truth.csv").motions[1], [0.1, 0, 0, 0, 0, 30])


def test_supersampled_stills_differ_only_around_the_cube(tmp_path):
    poses = tmp_path / "poses.csv"
    poses.write_text("surge,sway,heave,roll,pitch,yaw\n0,0,0,0,0,0\n")
    images = {}
    for ss in ("1", "2"):
        res = _run(str(tmp_path / ss), "--static", str(poses), "--scene", "cube", "--resolution", "640x360",
                   "--noise", "0", "--supersample", ss)
        assert res.exit_code == 0, res.output
        images[ss] = cv2.imread(str(tmp_path / ss / "image_0000.png")).astype(int)
    diff = np.abs(images["1"] - images["2"]).max(axis=2)
    ys, xs = np.nonzero(diff)
    assert diff.max() >= 2  # the cube's edges
    assert xs.max() - xs.min() < 120 and ys.max() - ys.min() < 120  # and nowhere else (same noise)


def _one_error_line(res):
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    return len(lines) == 1 and "rror" in lines[0]


def test_bad_options_give_one_line_and_a_nonzero_exit(tmp_path):
    for args in (["--fps", "abc"], ["--fps", "-3"], ["--resolution", "12x"], ["--resolution", "321x180"],
                 ["--crf", "99"], ["--contrast", "0"], ["--scene", "boat"], ["--duration", "0"],
                 ["--supersample", "0"], ["--supersample", "9"]):
        res = _run(str(tmp_path / "x"), *args)
        assert res.exit_code != 0, args
        assert _one_error_line(res), (args, res.output)


def test_a_bad_poses_file_is_named_in_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("surge,sway\n0,0\n")
    res = _run(str(tmp_path / "x"), "--static", str(bad))
    assert res.exit_code == 2
    assert _one_error_line(res) and "bad.csv" in res.output and "heave" in res.output
