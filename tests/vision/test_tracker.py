"""Seeded tracking against the renderer's ground truth (points and poses)."""

import cv2
import numpy as np
import pytest

from vesselmotion.errors import TrackingError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.sources import open_source
from vesselmotion.vision.pose import SolverConfig, solve_pose
from vesselmotion.vision.tracker import TrackerConfig, VesselTracker


def _load(clip):
    return read_camera(clip.camera), read_vessel(clip.vessel), read_seed(clip.seed)


def _frames(clip, n=None):
    with open_source(clip.video) as src:
        out = [f.image for f in src]
    return out[:n] if n else out


def test_seed_refined_to_subpixel_corners(small_clip):
    cam, vessel, seed = _load(small_clip)
    truth = np.load(small_clip.folder / "truth_points.npz")
    key = {(t, p): i for i, (t, p) in enumerate(zip(truth["targets"], truth["points"]))}
    img = _frames(small_clip, 1)[0]
    m = VesselTracker(cam, vessel).initialise(img, seed.targets)
    assert m.status == "ok"
    cube_err = [np.linalg.norm(o.xy_px - truth["xy_px"][0, key[(o.target, o.name)]])
                for o in m.points if o.target.startswith("cube")]
    # The seed clicks are up to ~2 px off; the refined corners must be far better.
    seed_err = [np.linalg.norm(np.asarray(xy) - truth["xy_px"][0, key[(t, p)]])
                for t, pts in seed.targets.items() if t.startswith("cube") for p, xy in pts.items()]
    assert len(cube_err) >= 12
    assert np.median(cube_err) < 0.15 < np.median(seed_err)
    # Every point reports an uncertainty.
    assert all(0 < o.sigma_px < 1 for o in m.points)


def test_tracked_poses_follow_truth(small_clip):
    cam, vessel, seed = _load(small_clip)
    truth = np.load(small_clip.folder / "truth_points.npz")
    frames = _frames(small_clip)
    tr = VesselTracker(cam, vessel)
    results = [tr.initialise(frames[0], seed.targets)] + [tr.track(f) for f in frames[1:]]
    assert all(r.status == "ok" for r in results)
    T_true = truth["T_cam_from_vessel"]
    t_err_mm = [1000 * np.linalg.norm(r.T_cam_from_vessel[:3, 3] - T_true[i][:3, 3]) for i, r in enumerate(results)]
    assert np.sqrt(np.mean(np.square(t_err_mm))) < 5.0  # absolute pose at 3 m, half-HD
    assert max(r.rms_px for r in results) < 0.6
    # Per-target health is reported for every target of the vessel.
    assert set(results[-1].target_rms_px) == {t.name for t in vessel.targets}


def test_lost_frame_is_marked_and_tracking_recovers(small_clip):
    cam, vessel, seed = _load(small_clip)
    frames = _frames(small_clip, 12)
    tr = VesselTracker(cam, vessel)
    tr.initialise(frames[0], seed.targets)
    for f in frames[1:5]:
        assert tr.track(f).status == "ok"
    # The camera sees nothing (a lens cap, a blinding flash): no edges, no pose.
    blank = np.full_like(frames[5], 128)
    for _ in range(3):
        lost = tr.track(blank)
        assert lost.status == "lost" and lost.T_cam_from_vessel is None
    back = [tr.track(f) for f in frames[8:12]]
    assert all(r.status == "ok" for r in back)


def test_posit_reports_its_own_pose_while_tracking_stays_least_squares(small_clip):
    cam, vessel, seed = _load(small_clip)
    truth = np.load(small_clip.folder / "truth_points.npz")
    frames = _frames(small_clip, 12)
    posit = VesselTracker(cam, vessel, TrackerConfig(solver=SolverConfig(method="posit", refine=False)))
    default = VesselTracker(cam, vessel)
    rp = [posit.initialise(frames[0], seed.targets)] + [posit.track(f) for f in frames[1:]]
    rd = [default.initialise(frames[0], seed.targets)] + [default.track(f) for f in frames[1:]]
    assert all(r.status == "ok" for r in rp + rd)
    for i, (a, b) in enumerate(zip(rp, rd)):
        # Same points, a different solver: POSIT's pose is really the one reported...
        assert np.abs(a.T_cam_from_vessel - b.T_cam_from_vessel).max() > 1e-7
        # ...and its image RMS is above the least-squares one on the same points (an
        # unweighted solve: the default tracker's own pose is weighted, so its RMS is not
        # the least possible).
        X = np.array([o.xyz_m for o in a.points])
        uv = np.array([o.xy_px for o in a.points])
        ls = solve_pose(X, uv, cam, SolverConfig(method="sqpnp", refine=True))
        assert a.rms_px >= ls.rms_px - 1e-9
        assert np.linalg.norm(a.T_cam_from_vessel[:3, 3] - truth["T_cam_from_vessel"][i][:3, 3]) < 0.02


@pytest.mark.parametrize(
    "seed_targets, words",
    [
        ({}, "at least 4"),
        ({"cube_fwd": {"+x+y+z": (10.0, 10.0), "-x-y-z": (20.0, 30.0)}}, "at least 4"),
        ({"no_such_target": {"a": (1.0, 2.0)}}, "no target"),
    ],
)
def test_bad_seed_is_refused(small_clip, seed_targets, words):
    cam, vessel, _ = _load(small_clip)
    img = _frames(small_clip, 1)[0]
    with pytest.raises((TrackingError, KeyError), match=words):
        VesselTracker(cam, vessel).initialise(img, seed_targets)


def test_track_before_initialise_is_an_error(small_clip):
    cam, vessel, _ = _load(small_clip)
    with pytest.raises(TrackingError, match="not been initialised"):
        VesselTracker(cam, vessel).track(np.zeros((540, 960), np.uint8))


def test_still_settings_trim_the_corners_and_a_plate_replaces_the_contrast_weighting(tmp_path, monkeypatch):
    """TrackerConfig.still searches the edges with the still trims and, without a background
    plate, weights the lines by their contrast; with a plate the texture is corrected instead
    and the weighting is off. Each measures the still cube within 0.5 mm of the truth."""
    from dataclasses import replace

    from vesselmotion.bench.verification import VerificationSetup, verification_scene
    from vesselmotion.synth.motions import T_earth_from_vessel
    from vesselmotion.synth.render import FrameRenderer, RenderOptions
    from vesselmotion.synth.truth import truth_points
    from vesselmotion.synth.writer import seed_from_truth
    from vesselmotion.vision import tracker as tr

    setup = VerificationSetup(resolution_wh=(960, 540), distance_m=1.2, aim_m=(0.0, 0.0, 0.0), seed=3)
    scene = verification_scene(setup)
    opts = RenderOptions(seed=3, supersample=2)
    r = FrameRenderer(scene, opts)
    T = T_earth_from_vessel(np.zeros((1, 6)))[0]
    img = cv2.cvtColor(r.finish(r.render(T, 0.0), 0), cv2.COLOR_RGB2GRAY)
    rb = FrameRenderer(replace(scene, bodies=()), opts)
    plate = np.mean([cv2.cvtColor(rb.finish(rb.render(T, 0.0), 100 + k), cv2.COLOR_RGB2GRAY) for k in range(4)], axis=0)
    seed = seed_from_truth(truth_points(scene, T), 0, np.random.default_rng(0)).targets
    searches, contrasts = [], []
    real_m, real_r = tr.measure_cuboid_edges, tr.refine_pose_on_edges
    monkeypatch.setattr(tr, "measure_cuboid_edges", lambda *a, **k: searches.append(k.get("search")) or real_m(*a, **k))
    monkeypatch.setattr(tr, "refine_pose_on_edges", lambda *a, **k: contrasts.append(k.get("contrast_px")) or real_r(*a, **k))
    truth_T = scene.T_cam_from_earth @ T
    for background, contrast in ((None, tr.STILL_CONTRAST_PX), (plate, 0.0)):
        searches.clear()
        contrasts.clear()
        m = tr.VesselTracker(scene.camera, scene.vessel, tr.TrackerConfig(still=True), background).initialise(img, seed)
        assert m.status == "ok"
        assert np.linalg.norm(m.T_cam_from_vessel[:3, 3] - truth_T[:3, 3]) < 5e-4
        assert searches and all(s.trim_px == tr.STILL_TRIM_PX and s.corner_clearance_px == tr.STILL_CORNER_CLEARANCE_PX
                                for s in searches)
        assert contrasts and set(contrasts) == {contrast}
    with pytest.raises(ValueError, match="plate is 10x10 px but the camera's frames are 960x540"):
        tr.VesselTracker(scene.camera, scene.vessel, tr.TrackerConfig(still=True), np.zeros((10, 10)))
