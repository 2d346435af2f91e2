"""The unseeded cuboid detector against the renderer's ground truth (truth_points.npz).

The renderer draws the scene from its own geometry and writes where every target corner
truly is and whether it can be seen; the detector only gets the pixels, the camera and the
vessel. A corner is "correctly labelled" when the truth position of the corner of that
*name* is within 2 px of where the detector put it.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vesselmotion.errors import TrackingError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.sources import open_source
from vesselmotion.motion.rotations import rotation_angle
from vesselmotion.synth.motions import random_motion
from vesselmotion.synth.presets import default_scene, single_cube_scene
from vesselmotion.synth.render import RenderOptions
from vesselmotion.synth.writer import render_clip, render_static
from vesselmotion.targets import CUBOID_FACES, Target, Vessel
from vesselmotion.vision.cuboid import cuboid_view
from vesselmotion.vision.detect_cuboid import DetectConfig, LabellingConfig, detect_vessel
from vesselmotion.vision.labelling import CubeCandidate, enumerate_labellings
from vesselmotion.vision.tracker import VesselTracker

STARBOARD = DetectConfig(labelling=LabellingConfig(viewing_side="starboard"))


class Scene:
    """Rendered frames with their camera, vessel and truth."""

    def __init__(self, folder, frames):
        self.folder = folder
        self.camera = read_camera(folder / "camera.json")
        self.vessel = read_vessel(folder / "vessel.json")
        self.truth = np.load(folder / "truth_points.npz")
        self.frames = frames
        self.index = {(str(t), str(p)): i for i, (t, p) in
                      enumerate(zip(self.truth["targets"], self.truth["points"]))}

    def xy(self, k, target, corner):
        return self.truth["xy_px"][k, self.index[(target, corner)]]

    def visible(self, k, target):
        return {p for (t, p), i in self.index.items() if t == target and self.truth["visible"][k, i]}


def _static(tmp_path_factory, scene, poses, options):
    folder = tmp_path_factory.mktemp("static")
    render_static(scene, poses, folder, options)
    with open_source(folder, fps=1.0) as src:
        frames = [f.image for f in src]
    return Scene(folder, frames)


#: (resolution, render seed, contrast): the study's set-up, glints on, changing light.
STUDY_CASES = [((1280, 720), 2, 1.0), ((1280, 720), 5, 0.6), ((1920, 1080), 3, 0.8)]


@pytest.fixture(scope="module", params=STUDY_CASES, ids=lambda c: f"{c[0][0]}x{c[0][1]}-seed{c[1]}-c{c[2]}")
def study(request, tmp_path_factory):
    wh, seed, contrast = request.param
    poses = np.vstack([np.zeros(6), random_motion(seed).at([6.0])])  # frame 0 and a later one
    return _static(tmp_path_factory, default_scene(wh), poses, RenderOptions(seed=seed, contrast=contrast))


@pytest.fixture(scope="module")
def study_720(tmp_path_factory):
    return _static(tmp_path_factory, default_scene((1280, 720)), np.zeros((1, 6)), RenderOptions(seed=7))


@pytest.fixture(scope="module")
def lone_cube(tmp_path_factory):
    return _static(tmp_path_factory, single_cube_scene((1280, 720)), np.zeros((1, 6)), RenderOptions(seed=4))


def _assert_matches_truth(scene, k, det, tol_px=2.0):
    errors = []
    for target, corners in det.targets.items():
        assert set(corners) <= scene.visible(k, target), f"{target}: labels hidden corners"
        errors += [np.linalg.norm(xy - scene.xy(k, target, name)) for name, xy in corners.items()]
    assert max(errors) < tol_px
    return np.array(errors)


@pytest.mark.parametrize("k", [0, 1])
def test_corners_and_labels_match_truth(study, k):
    det = detect_vessel(study.frames[k], study.camera, study.vessel, STARBOARD)
    errors = _assert_matches_truth(study, k, det)
    assert set(det.targets) == {"cube_fwd", "cube_aft"}
    # Each cube shows 7 corners; a narrow face seen obliquely may give only 6.
    assert all(len(c) >= 6 for c in det.targets.values())
    assert np.median(errors) < 0.3  # sub-pixel, from the edge line fits
    T_true = study.truth["T_cam_from_vessel"][k]
    assert np.linalg.norm(det.T_cam_from_vessel[:3, 3] - T_true[:3, 3]) < 0.01
    assert det.rms_px < 0.5 and det.runner_up_ratio >= 3


def test_two_identical_cubes_need_the_viewing_side(study_720):
    # Two equal cubes at one deck height look the same after a half turn of the vessel
    # about the vertical through their midpoint: the fit cannot decide, so it must refuse.
    with pytest.raises(TrackingError, match=r"ambiguous.*viewing_side '(port|starboard)'"):
        detect_vessel(study_720.frames[0], study_720.camera, study_720.vessel)
    port = DetectConfig(labelling=LabellingConfig(viewing_side="port"))
    det = detect_vessel(study_720.frames[0], study_720.camera, study_720.vessel, port)
    # The mirror answer: every corner name lands on the other cube's corner.
    wrong = [np.linalg.norm(xy - study_720.xy(0, t, n))
             for t, corners in det.targets.items() for n, xy in corners.items()]
    assert min(wrong) > 5.0


def test_lone_cube_is_refused_unless_the_viewing_side_decides(lone_cube):
    img, cam, vessel = lone_cube.frames[0], lone_cube.camera, lone_cube.vessel
    with pytest.raises(TrackingError, match="ambiguous.*seed or the camera's viewing side"):
        detect_vessel(img, cam, vessel)
    # "starboard" leaves the bow and stern quarters: still two answers.
    with pytest.raises(TrackingError, match="viewing_side 'bow' or 'stern'|viewing_side 'stern' or 'bow'"):
        detect_vessel(img, cam, vessel, DetectConfig(labelling=LabellingConfig(viewing_side="starboard")))
    both = DetectConfig(labelling=LabellingConfig(viewing_side=("starboard", "bow")))
    det = detect_vessel(img, cam, vessel, both)
    _assert_matches_truth(lone_cube, 0, det)
    assert set(det.targets["cube"]) == lone_cube.visible(0, "cube") and len(det.targets["cube"]) == 7


@pytest.mark.parametrize("corner", ["+x+y+z", "+x-y-z"])
def test_a_hidden_corner_is_left_out_and_the_rest_labelled(study_720, corner):
    img = study_720.frames[0].copy()
    c = study_720.xy(0, "cube_fwd", corner)
    edge_px = np.linalg.norm(study_720.xy(0, "cube_fwd", "+x-y+z") - study_720.xy(0, "cube_fwd", "+x-y-z"))
    cv2.circle(img, (int(round(c[0])), int(round(c[1]))), int(0.25 * edge_px), 60, -1)  # deck-dark occluder
    det = detect_vessel(img, study_720.camera, study_720.vessel, STARBOARD)
    _assert_matches_truth(study_720, 0, det)
    assert set(det.targets["cube_fwd"]) == study_720.visible(0, "cube_fwd") - {corner}


def _cubes_painted_over(scene, k):
    img = scene.frames[k].copy()
    for target in ("cube_fwd", "cube_aft"):
        pts = np.array([scene.xy(k, target, n) for n in scene.vessel.target(target).point_names], np.float32)
        mask = np.zeros_like(img)
        cv2.fillConvexPoly(mask, cv2.convexHull(pts).astype(np.int32), 1)
        mask = cv2.dilate(mask, np.ones((7, 7), np.uint8))
        ring = cv2.dilate(mask, np.ones((9, 9), np.uint8)) - mask
        img[mask > 0] = int(np.median(img[ring > 0]))
    return img


@pytest.mark.parametrize("what", ["water only", "grey", "cubes painted over"])
def test_no_vessel_is_an_error_not_an_answer(study_720, what):
    h, w = study_720.frames[0].shape
    if what == "water only":  # the frame's top band holds only water (texture, glints): stretch it
        img = cv2.resize(study_720.frames[0][: h // 5], (w, h), interpolation=cv2.INTER_LINEAR)
    elif what == "grey":
        img = np.full_like(study_720.frames[0], 50)
    else:
        img = _cubes_painted_over(study_720, 0)
    with pytest.raises(TrackingError, match="no cube found|no labelling"):
        detect_vessel(img, study_720.camera, study_720.vessel, STARBOARD)


def test_region_of_interest_and_predicted_pose(study_720):
    s, img = study_720, study_720.frames[0]
    full = detect_vessel(img, s.camera, s.vessel, STARBOARD)
    T_true = s.truth["T_cam_from_vessel"][0]
    around = detect_vessel(img, s.camera, s.vessel, STARBOARD, predicted_T_cam_from_vessel=T_true)
    assert around.targets.keys() == full.targets.keys()
    for t in full.targets:
        assert around.targets[t].keys() == full.targets[t].keys()
    pts = np.array([s.xy(0, t, n) for t in ("cube_fwd", "cube_aft") for n in s.vessel.target(t).point_names])
    x0, y0 = pts.min(axis=0) - 40
    x1, y1 = pts.max(axis=0) + 40
    box = (int(x0), int(y0), int(x1 - x0), int(y1 - y0))
    crop = DetectConfig(roi_xywh=box, labelling=STARBOARD.labelling)
    _assert_matches_truth(s, 0, detect_vessel(img, s.camera, s.vessel, crop))
    empty_corner = DetectConfig(roi_xywh=(0, 0, 200, 120), labelling=STARBOARD.labelling)
    with pytest.raises(TrackingError, match="no cube found"):
        detect_vessel(img, s.camera, s.vessel, empty_corner)


def test_bad_inputs_are_refused(study_720):
    s = study_720
    bridge_only = Vessel("no cubes", (s.vessel.target("bridge"),))
    with pytest.raises(TrackingError, match="no cuboid target"):
        detect_vessel(s.frames[0], s.camera, bridge_only)
    with pytest.raises(ValueError, match="uint8"):
        detect_vessel(s.frames[0].astype(float), s.camera, s.vessel)
    with pytest.raises(ValueError, match="viewing_side"):
        LabellingConfig(viewing_side="portside")
    with pytest.raises(ValueError, match="opposite"):
        LabellingConfig(viewing_side=("port", "starboard"))


def _projected_candidate(target: Target, camera, R, t) -> tuple[CubeCandidate, tuple[str, ...]]:
    """A candidate from exact projections of the visible faces, in a scrambled corner order."""
    view = cuboid_view(target, R, t)
    names = [view.corners[i] for i in np.random.default_rng(0).permutation(len(view.corners))]
    xy = camera.project_pose(target.points_array(names), R, t)
    faces = tuple(tuple(names.index(c) for c in CUBOID_FACES[f][1]) for f in view.faces)
    return CubeCandidate(xy, np.ones(len(names), bool), faces), tuple(names)


def test_labellings_of_an_oblique_cube_are_its_four_yaws(lone_cube):
    cam, target = lone_cube.camera, lone_cube.vessel.target("cube")
    T = lone_cube.truth["T_cam_from_vessel"][0]
    cand, true_names = _projected_candidate(target, cam, T[:3, :3], T[:3, 3])
    labs = enumerate_labellings(cand)
    assert len(cand.faces) == 3 and len(labs) == 4
    assert true_names in [lab.corners for lab in labs]
    # Every kept labelling puts +z on the same image face (the top) and never shows -z.
    top = {frozenset(f) for f, name in zip(cand.faces, labs[0].faces) if name == "+z"}
    for lab in labs:
        assert "-z" not in lab.faces
        assert {frozenset(f) for f, name in zip(cand.faces, lab.faces) if name == "+z"} == top
    # The camera upside down: no labelling keeps +z up.
    flipped = CubeCandidate(cand.xy_px * [1, -1], cand.observed, tuple(f[::-1] for f in cand.faces))
    assert enumerate_labellings(flipped) == ()


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clip")
    render_clip(default_scene((1280, 720)), folder, duration_s=0.4, fps=25.0, options=RenderOptions(seed=11))
    with open_source(folder / "video.mp4") as src:
        frames = [f.image for f in src]
    return Scene(folder, frames)


def _pose_errors(T, T_true):
    return (1000 * np.linalg.norm(T[:3, 3] - T_true[:3, 3]),
            np.degrees(rotation_angle(T[:3, :3], T_true[:3, :3])))


@pytest.mark.parametrize("k", [0, 1])
def test_detection_seeds_the_tracker(study, k):
    img = study.frames[k]
    det = detect_vessel(img, study.camera, study.vessel, STARBOARD)
    m = VesselTracker(study.camera, study.vessel).initialise(img, det.targets)
    assert m.status == "ok"
    err_mm, err_deg = _pose_errors(m.T_cam_from_vessel, study.truth["T_cam_from_vessel"][k])
    assert err_mm < 2.0 and err_deg < 0.25  # absolute attitude from one frame of 14 corners


@pytest.mark.parametrize("k", [0, 9])
def test_detection_in_video_seeds_as_well_as_a_click(clip, k):
    img = clip.frames[k]  # H.264-compressed
    det = detect_vessel(img, clip.camera, clip.vessel, STARBOARD)
    _assert_matches_truth(clip, k, det)
    m = VesselTracker(clip.camera, clip.vessel).initialise(img, det.targets)
    assert m.status == "ok"
    err_mm, err_deg = _pose_errors(m.T_cam_from_vessel, clip.truth["T_cam_from_vessel"][k])
    assert err_mm < 5.0 and err_deg < 0.2  # the tracker's own absolute accuracy at 720p, H.264
    if k == 0:  # the renderer's seed.json: an operator's clicks, up to 2 px off
        seed = read_seed(clip.folder / "seed.json")
        clicked = VesselTracker(clip.camera, clip.vessel).initialise(img, seed.targets)
        assert _pose_errors(m.T_cam_from_vessel, clicked.T_cam_from_vessel)[0] < 0.2


def test_lone_cube_seen_along_its_diagonal_is_refused_not_mislabelled(tmp_path):
    # Regression: with the camera near the cube's diagonal, "starboard bow" cannot tell a
    # yaw of +45 deg from one of -45 deg (a cube is 4-fold symmetric about z); the detector
    # once picked one by noise and reported it. It must refuse or be right.
    from vesselmotion.errors import TrackingError as _TE
    from vesselmotion.formats.camera import read_camera as _rc
    from vesselmotion.formats.vessel import read_vessel as _rv
    from vesselmotion.synth.presets import single_cube_scene as _scene
    from vesselmotion.synth.writer import render_static as _render
    from vesselmotion.vision.detect_cuboid import DetectConfig as _DC, detect_vessel as _detect
    from vesselmotion.vision.labelling import LabellingConfig as _LC

    poses = np.array([[0, 0, 0, 0, 0, 45.0], [0, 0, 0, 0, 0, -45.0], [0, 0, 0, 45.0, 0, 0]])
    _render(_scene((1280, 720)), poses, tmp_path)
    cam, vessel = _rc(tmp_path / "camera.json"), _rv(tmp_path / "vessel.json")
    truth = np.load(tmp_path / "truth_points.npz")
    key = {(t, p): i for i, (t, p) in enumerate(zip(truth["targets"], truth["points"]))}
    cfg = _DC(labelling=_LC(viewing_side="starboard bow", max_tilt_deg=60))
    for k in range(len(poses)):
        img = cv2.imread(str(tmp_path / f"image_{k:04d}.png"), cv2.IMREAD_GRAYSCALE)
        try:
            det = _detect(img, cam, vessel, cfg)
        except _TE:
            continue
        for t, pts in det.targets.items():
            for p, xy in pts.items():
                assert np.linalg.norm(xy - truth["xy_px"][k, key[(t, p)]]) < 2.0


def _drawn(polys_px, size=(160, 120), fg=200.0, bg=60.0, ss=8):
    """Polygons drawn with area coverage (ss x ss sub-samples per pixel), blurred 0.7 px."""
    w, h = size
    big = np.zeros((h * ss, w * ss), np.float32)
    for p in polys_px:
        cv2.fillPoly(big, [np.round((np.asarray(p, float) + 0.5) * ss - 0.5).astype(np.int32)], 1.0)
    cov = big.reshape(h, ss, w, ss).mean(axis=(1, 3))
    return np.clip(cv2.GaussianBlur(bg + (fg - bg) * cov, (0, 0), 0.7), 0, 255).astype(np.uint8)


def test_a_thin_slanted_face_is_a_face_and_an_l_shape_is_not():
    from vesselmotion.vision.cuboid_faces import FaceConfig, _face_polygons

    # A cube's top seen from low down: 34 x 12 px, sides slanted ~17 deg. Its eroded
    # interior is a staircase the convex hull spans; it used to fail the solidity test.
    thin = [[50, 60], [84, 50], [90, 62], [56, 72]]
    polys, _ = _face_polygons(_drawn([thin]), FaceConfig())
    assert len(polys) == 1
    centre = np.mean(polys[0], axis=0)
    assert np.linalg.norm(centre - np.mean(thin, axis=0)) < 1.5
    # Two faces run together (an L, 40 x 40 px with a 20 px notch) are not one face.
    ell = [[40, 30], [80, 30], [80, 50], [60, 50], [60, 70], [40, 70]]
    assert _face_polygons(_drawn([ell]), FaceConfig())[0] == []
    with pytest.raises(ValueError, match="jagged_px_per_px"):
        FaceConfig(jagged_px_per_px=0.8)  # more than a staircase can lack: anything would pass


def test_a_far_cube_with_a_thin_top_is_found_and_labelled(tmp_path):
    # The static test's cube moved 1.5 m away from the camera (bench verification, surge
    # -1500 mm): its top face is ~10 px tall in the image. Detection used to refuse it.
    from vesselmotion.bench.verification import VerificationSetup, verification_scene

    scene = verification_scene(VerificationSetup())
    n = 6  # frames of the still pose, each with its own sensor noise
    render_static(scene, np.tile([-1.5, 0, 0, 0, 0, 0], (n, 1)), tmp_path, RenderOptions(seed=1))
    found = Scene(tmp_path, [cv2.imread(str(tmp_path / f"image_{k:04d}.png"), cv2.IMREAD_GRAYSCALE) for k in range(n)])
    cfg = DetectConfig(labelling=LabellingConfig(viewing_side="starboard bow", max_tilt_deg=60))
    offsets = []
    for k in range(n):
        det = detect_vessel(found.frames[k], found.camera, found.vessel, cfg)
        _assert_matches_truth(found, k, det)  # every corner named right (within 2 px)
        assert len(det.targets["cube"]) >= 6
        m = VesselTracker(found.camera, found.vessel).initialise(found.frames[k], det.targets)
        T_true = found.truth["T_cam_from_vessel"][k]
        assert m.status == "ok" and _pose_errors(m.T_cam_from_vessel, T_true)[1] < 0.5
        offsets.append(1000 * (m.T_cam_from_vessel[:3, 3] - T_true[:3, 3]))
    # A 34 px cube 4.7 m away: one frame's position scatters by 2-3 mm along the line of
    # sight (up to 8 mm over 16 frames), so it is judged on the frames' mean, against the
    # 5 mm a wrong frame is. The corner solve is ~3 mm off in depth here (16 frames: 1.4,
    # 0.2, 2.8 mm in camera axes, the same before the signed-gradient centroid).
    assert np.linalg.norm(np.mean(offsets, axis=0)) < 5.0
