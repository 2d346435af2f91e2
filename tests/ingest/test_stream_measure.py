"""The live measurer against the synthetic loop's ground truth (frames from the file)."""

from __future__ import annotations

import numpy as np
import pytest
from rtsp_server import loop_clip

from vesselmotion.errors import TrackingError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.live_measure import LiveMeasurer, LiveSetup
from vesselmotion.ingest.sources import open_source
from vesselmotion.motion.poses import motions_from_poses
from vesselmotion.synth.motions import T_earth_from_vessel
from vesselmotion.targets import Vessel
from vesselmotion.vision.detect_cuboid import DetectConfig, LabellingConfig

# The engine's accuracy on this H.264 clip at 960x540 (the recorded-file pipeline reaches
# about 4.5 mm and 0.17 deg worst case on it): a wrong zero or a lost frame would be cm.
MAX_ERR_M, MAX_ERR_DEG = 0.008, 0.35


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    clip = loop_clip(tmp_path_factory.getbasetemp() / "loop_clip")
    camera, vessel = read_camera(clip.file("camera.json")), read_vessel(clip.file("vessel.json"))
    frames = [f.image for f in open_source(clip.file("video.mp4"))]
    truth = read_motions(clip.file("truth.csv")).motions
    return camera, vessel, read_seed(clip.file("seed.json"), vessel), frames, truth


def _truth_from(truth: np.ndarray, ref: int, frames: list[int]) -> np.ndarray:
    """Truth motions of loop frames ``frames`` with the earth axes of frame ``ref``."""
    T = T_earth_from_vessel(truth)
    return motions_from_poses(T[frames], T[ref])


def _errors(measured: np.ndarray, expected: np.ndarray) -> tuple[float, float]:
    err = np.abs(measured - expected)
    return float(np.max(err[:, :3])), float(np.max(err[:, 3:]))


def test_seeded_stream_is_measured_from_its_first_frame(loop):
    camera, vessel, seed, frames, truth = loop
    references = []
    measurer = LiveMeasurer(LiveSetup(camera, vessel, seed.targets), on_reference=references.append)
    results = [measurer.measure(image) for image in frames]
    assert [r.status for r in results] == ["ok"] * len(frames)
    assert len(references) == 1 and np.array_equal(references[0], measurer.reference)
    measured = np.array([r.motions for r in results])
    np.testing.assert_allclose(measured[0], 0.0, atol=1e-9)
    err_m, err_deg = _errors(measured, truth)  # the truth's zero is frame 0 too
    assert err_m < MAX_ERR_M and err_deg < MAX_ERR_DEG


def test_a_resumed_session_keeps_its_stored_zero(loop):
    camera, vessel, seed, frames, truth = loop
    first = LiveMeasurer(LiveSetup(camera, vessel, seed.targets))
    poses = [first.measure(image).T_cam_from_vessel for image in frames[:60]]
    # A restarted service: a new measurer with the pose of frame 50 as the stored zero.
    called = []
    resumed = LiveMeasurer(LiveSetup(camera, vessel, seed.targets), reference=poses[50],
                           on_reference=called.append)
    measured = np.array([resumed.measure(image).motions for image in frames[:40]])
    assert called == []
    err_m, err_deg = _errors(measured, _truth_from(truth, 50, list(range(40))))
    assert err_m < MAX_ERR_M and err_deg < MAX_ERR_DEG


def test_after_a_reconnect_the_vessel_is_found_again_with_the_same_zero(loop):
    camera, vessel, seed, frames, truth = loop
    setup = LiveSetup(camera, vessel, seed.targets,
                      DetectConfig(labelling=LabellingConfig(viewing_side="starboard")))
    measurer = LiveMeasurer(setup)
    for image in frames[:30]:
        assert measurer.measure(image).status == "ok"
    measurer.discontinuity()  # 1.6 s lost: the next frame is loop frame 70
    later = [measurer.measure(image) for image in frames[70:90]]
    assert [r.status for r in later] == ["ok"] * 20
    err_m, err_deg = _errors(np.array([r.motions for r in later]), _truth_from(truth, 0, list(range(70, 90))))
    assert err_m < MAX_ERR_M and err_deg < MAX_ERR_DEG


def test_unaided_start_uses_the_viewing_side(loop):
    camera, vessel, _, frames, truth = loop
    setup = LiveSetup(camera, vessel, None, DetectConfig(labelling=LabellingConfig(viewing_side="starboard")))
    measurer = LiveMeasurer(setup)
    results = [measurer.measure(image) for image in frames[:40]]
    first = next(k for k, r in enumerate(results) if r.status == "ok")
    assert first <= setup.acquire_every_frames + 1
    assert all(r.status == "ok" for r in results[first:])
    measured = np.array([r.motions for r in results[first:]])
    err_m, err_deg = _errors(measured, _truth_from(truth, first, list(range(first, 40))))
    assert err_m < MAX_ERR_M and err_deg < MAX_ERR_DEG


def test_frames_of_another_size_are_refused(loop):
    camera, vessel, seed, frames, _ = loop
    measurer = LiveMeasurer(LiveSetup(camera, vessel, seed.targets))
    with pytest.raises(TrackingError, match="960x540"):
        measurer.measure(np.zeros((1080, 1920), np.uint8))


def test_without_seed_a_vessel_needs_a_cuboid(loop):
    camera, vessel, _, _, _ = loop
    points_only = Vessel(vessel.name, tuple(t for t in vessel.targets if t.kind != "cuboid"))
    with pytest.raises(TrackingError, match="no cuboid"):
        LiveSetup(camera, points_only, None)


def test_a_blank_picture_is_lost_not_invented(loop):
    camera, vessel, seed, frames, _ = loop
    measurer = LiveMeasurer(LiveSetup(camera, vessel, seed.targets))
    blank = measurer.measure(np.full_like(frames[0], 128))
    assert blank.status == "lost" and blank.motions is None and measurer.reference is None
