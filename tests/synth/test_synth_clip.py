"""Clips, still images and their ground-truth files; the motion model; frame rates."""

from fractions import Fraction

import av
import cv2
import numpy as np
import pytest

from vesselmotion.errors import FormatError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.motion.series import DOFS
from vesselmotion.synth.motions import MotionRanges, T_earth_from_vessel, random_motion, read_poses_csv
from vesselmotion.synth.presets import default_scene, single_cube_scene
from vesselmotion.synth.render import FrameRenderer, RenderOptions
from vesselmotion.synth.writer import frame_rate, render_clip, render_static

TINY = (320, 180)


def _decode(path):
    with av.open(str(path)) as c:
        st = c.streams.video[0]
        frames = [(float(f.pts * st.time_base), f.to_ndarray(format="gray")) for f in c.decode(video=0)]
    return [t for t, _ in frames], [g for _, g in frames]


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    out = tmp_path_factory.mktemp("clip")
    summary = render_clip(default_scene(TINY), out, duration_s=0.4, fps=25.0, options=RenderOptions(seed=3))
    return out, summary


def test_clip_writes_every_file_and_decodes_with_pts_times(clip):
    out, summary = clip
    assert summary.n_frames == 10 and summary.size_wh == TINY
    for name in summary.files:
        assert (out / name).stat().st_size > 0
    times, frames = _decode(out / "video.mp4")
    assert len(frames) == 10 and frames[0].shape == (180, 320)
    np.testing.assert_allclose(times, np.arange(10) / 25.0, atol=1e-9)


def test_truth_csv_starts_at_zero_and_counts_visible_points(clip):
    out, _ = clip
    series = read_motions(out / "truth.csv")
    npz = np.load(out / "truth_points.npz")
    np.testing.assert_allclose(series.t_s, np.arange(10) / 25.0, atol=1e-6)
    assert np.all(series.motions[0] == 0.0) and np.any(series.motions[1:] != 0.0)
    assert set(series.status) == {"ok"} and np.all(series.rms_px == 0.0)
    np.testing.assert_array_equal(series.n_points, npz["visible"].sum(axis=1))
    motion = random_motion(3)
    np.testing.assert_allclose(series.motions, motion.at(np.arange(10) / 25.0), atol=1e-6)
    # 8 + 8 cube corners, 10 bridge corners, 6 ends of the hull's declared edges.
    assert npz["xy_px"].shape == (10, 32, 2) and npz["T_cam_from_vessel"].shape == (10, 4, 4)


def test_camera_vessel_and_seed_files_hold_the_truth(clip):
    out, _ = clip
    scene = default_scene(TINY)
    cam = read_camera(out / "camera.json")
    np.testing.assert_allclose(cam.camera_matrix, scene.camera.camera_matrix)
    np.testing.assert_allclose(cam.dist_coeffs, scene.camera.dist_coeffs)
    vessel = read_vessel(out / "vessel.json")
    for tgt in scene.vessel.targets:
        np.testing.assert_allclose(vessel.target(tgt.name).points_array(tgt.point_names), tgt.points_array())
    npz = np.load(out / "truth_points.npz")
    seed = read_seed(out / "seed.json")
    assert seed.frame == 0
    clicked = 0
    for k, (tname, pname) in enumerate(zip(npz["targets"], npz["points"])):
        given = seed.targets.get(str(tname), {}).get(str(pname))
        if not npz["visible"][0, k]:
            assert given is None  # a hidden point is absent
            continue
        off = np.linalg.norm(given - npz["xy_px"][0, k])
        assert off <= 2.0 + 1e-9
        clicked += off > 0.01
    assert clicked >= 10  # the clicks are perturbed, not the truth itself
    assert "-x+y-z" not in seed.targets["cube_fwd"]


def test_clip_is_reproducible_with_its_seed_and_differs_with_another(tmp_path):
    scene = default_scene((160, 90))
    runs = []
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        render_clip(scene, tmp_path / name, 0.2, 25.0, options=RenderOptions(seed=seed))
        runs.append(((tmp_path / name / "truth.csv").read_bytes(), _decode(tmp_path / name / "video.mp4")[1]))
    assert runs[0][0] == runs[1][0]
    assert all(np.array_equal(x, y) for x, y in zip(runs[0][1], runs[1][1]))
    assert runs[0][0] != runs[2][0]


def test_ntsc_rate_keeps_exact_timestamps(tmp_path):
    render_clip(default_scene((160, 90)), tmp_path, 0.1, 29.97, options=RenderOptions(glints=False))
    times, frames = _decode(tmp_path / "video.mp4")
    assert len(frames) == 2
    np.testing.assert_allclose(times, [0.0, 100 / 2997], atol=1e-9)
    np.testing.assert_allclose(read_motions(tmp_path / "truth.csv").t_s, [0.0, 100 / 2997], atol=1e-6)


@pytest.mark.parametrize("fps,expected", [(25.0, Fraction(25)), (29.97, Fraction(2997, 100)),
                                          (30000 / 1001, Fraction(30000, 1001)), (12.5, Fraction(25, 2))])
def test_frame_rate_is_exact(fps, expected):
    assert frame_rate(fps) == expected


@pytest.mark.parametrize("fps", [0.0, -25.0, 1000.0, float("nan")])
def test_frame_rate_rejects_nonsense(fps):
    with pytest.raises(ValueError):
        frame_rate(fps)


def test_random_motions_start_at_zero_are_seeded_and_in_range():
    t = np.linspace(0, 30, 3001)
    a, b, c = random_motion(1), random_motion(1), random_motion(2)
    assert np.all(a.at([0.0]) == 0.0)
    np.testing.assert_array_equal(a.at(t), b.at(t))
    assert not np.allclose(a.at(t), c.at(t))
    ranges = MotionRanges()
    for i, dof in enumerate(DOFS):
        lo, hi = ranges.amplitude[i]
        assert lo <= a.amplitudes[i, 0] <= hi
        assert np.all(a.amplitudes[i, 1:] <= 0.5 * a.amplitudes[i, 0])
        assert np.ptp(a.at(t)[:, i]) <= 4 * a.amplitudes[i].sum() + 1e-12
    assert np.all((a.periods_s >= 1.0) & (a.periods_s <= 12.0))
    assert np.all(a.at([]).shape == (0, 6))


def test_poses_map_vessel_axes_into_earth_axes():
    T = T_earth_from_vessel([[0.1, -0.2, 0.03, 0.0, 0.0, 90.0], [0.0, 0.0, 0.0, 90.0, 0.0, 0.0]])
    # Yaw 90 deg turns the bow (vessel +x) to earth +y; roll 90 deg turns port (+y) to up (+z).
    np.testing.assert_allclose(T[0] @ [1, 0, 0, 1], [0.1, 0.8, 0.03, 1], atol=1e-12)
    np.testing.assert_allclose(T[1] @ [0, 1, 0, 1], [0, 0, 1, 1], atol=1e-12)
    assert T_earth_from_vessel(np.empty((0, 6))).shape == (0, 4, 4)


def test_static_images_are_lossless_renders_of_each_pose(tmp_path):
    scene = single_cube_scene(TINY, distance_m=1.5)
    poses = np.array([[0, 0, 0, 0, 0, 0], [0.01, 0, 0, 0, 0, 0], [0, 0.2, 0, 0, 0, 45.0]])
    opts = RenderOptions(seed=9)
    summary = render_static(scene, poses, tmp_path, opts)
    assert summary.n_frames == 3
    renderer = FrameRenderer(scene, opts)
    for k, T in enumerate(T_earth_from_vessel(poses)):
        png = cv2.cvtColor(cv2.imread(str(tmp_path / f"image_{k:04d}.png")), cv2.COLOR_BGR2RGB)
        assert np.array_equal(png, renderer.finish(renderer.render(T, 0.0), k))
    series = read_motions(tmp_path / "truth.csv")
    np.testing.assert_allclose(series.motions, poses, atol=1e-7)
    np.testing.assert_array_equal(series.n_points, [7, 7, 7])
    with pytest.raises(ValueError, match="at least one pose"):
        render_static(scene, np.empty((0, 6)), tmp_path / "none", opts)


def test_poses_csv_reads_the_six_columns_and_names_bad_lines(tmp_path):
    good = tmp_path / "poses.csv"
    good.write_text("# static test\nlabel,surge,sway,heave,roll,pitch,yaw\nA,0.01,0,0,0,0,15\nB,0,0.5,0,30,0,0\n")
    np.testing.assert_array_equal(read_poses_csv(good), [[0.01, 0, 0, 0, 0, 15], [0, 0.5, 0, 30, 0, 0]])
    cases = {"missing.csv": ("surge,sway\n0,0\n", "missing heave"),
             "bad.csv": ("surge,sway,heave,roll,pitch,yaw\n0,0,x,0,0,0\n", "line 2"),
             "empty.csv": ("", "header"),
             "header_only.csv": ("surge,sway,heave,roll,pitch,yaw\n", "at least one pose")}
    for name, (text, words) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(FormatError, match=words):
            read_poses_csv(tmp_path / name)
