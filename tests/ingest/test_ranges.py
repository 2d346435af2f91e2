"""Range planning (ingest.ranges), the reference pose and how a range starts (ingest.range_start)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from vesselmotion.errors import TrackingError, VideoOpenError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.seed import Seed, read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.frames import Frame
from vesselmotion.ingest.pipeline import FrameRecord, measure_frames
from vesselmotion.ingest.range_start import (RangeContext, ReferencePose, find_reference,
                                             measure_range, series_against_pose,
                                             targets_from_pose, viewing_side_from_pose)
from vesselmotion.ingest.ranges import index_stream, plan_ranges, video_frames
from vesselmotion.ingest.sources import open_source
from vesselmotion.motion.rotations import matrix_from_rpy
from vesselmotion.synth.presets import look_at
from vesselmotion.vision.camera import CameraModel
from vesselmotion.vision.detect_cuboid import DetectConfig
from vesselmotion.vision.labelling import LabellingConfig

NOISE_M, NOISE_DEG = 2e-3, 0.2  # a fresh start against continuous tracking (module docstring)


@pytest.mark.parametrize(("n_frames", "n_ranges", "keyframes", "expected"), [
    (0, 3, (), ()),
    (10, 1, (), ((0, 10),)),
    (10, 3, (), ((0, 3), (3, 7), (7, 10))),
    (2, 5, (), ((0, 1), (1, 2))),                         # never more ranges than frames
    (250, 2, (0, 137), ((0, 137), (137, 250))),           # 12 frames from the cut: snapped
    (250, 2, (0, 200), ((0, 125), (125, 250))),           # 75 frames away: too far to snap
    (100, 4, (0, 24, 26, 51, 99), ((0, 24), (24, 51), (51, 75), (75, 100))),
])
def test_plan_ranges(n_frames, n_ranges, keyframes, expected) -> None:  # noqa: ANN001
    assert plan_ranges(n_frames, n_ranges, keyframes) == expected


def test_plan_ranges_refuses_nonsense() -> None:
    with pytest.raises(ValueError, match="n_ranges >= 1"):
        plan_ranges(10, 0)


@pytest.mark.parametrize(("eye", "side"), [
    ((2.0, -2.1, 1.3), ("starboard", "bow")),
    ((-3.0, 2.0, 1.0), ("port", "stern")),
    ((0.3, 3.0, 1.0), ("port",)),      # nearly abeam: bow or stern is not clear
    ((0.0, 0.0, 4.0), ()),            # straight above: no side at all
])
def test_viewing_side_from_a_cameras_position(eye, side) -> None:  # noqa: ANN001
    target = (0.0, 0.0, 0.0) if eye[:2] != (0.0, 0.0) else (0.5, 0.0, 0.0)
    T_cam_from_vessel = look_at(eye, target)
    assert viewing_side_from_pose(T_cam_from_vessel) == side


def test_reference_pose_round_trips_through_json_exactly() -> None:
    T = np.eye(4)
    T[:3, :3] = matrix_from_rpy(np.radians([1.1, -2.3, 33.0]))
    T[:3, 3] = [0.123456789012345, -1.5, 3.0000000001]
    back = ReferencePose.from_dict(json.loads(json.dumps(ReferencePose(7, T).to_dict())))
    assert back.frame == 7 and np.array_equal(back.T_cam_from_vessel, T)
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        ReferencePose(0, np.eye(3))


def test_series_against_a_fixed_pose_by_hand() -> None:
    T_ref = np.eye(4)
    moved = np.eye(4)
    moved[:3, :3] = matrix_from_rpy(np.radians([0.0, 0.0, 2.0]))  # 2 deg of yaw
    moved[:3, 3] = [0.01, 0.0, -0.002]
    records = [FrameRecord(0, 0.0, "ok", T_ref, 0.1, 14), FrameRecord(1, 0.04, "ok", moved, 0.2, 12),
               FrameRecord(2, 0.08, "lost", None, 0.9, 3)]
    series = series_against_pose(records, T_ref)
    np.testing.assert_allclose(series.motions[1], [0.01, 0.0, -0.002, 0.0, 0.0, 2.0], atol=1e-12)
    assert np.all(series.motions[0] == 0) and np.all(np.isnan(series.motions[2]))
    assert series.n_points.tolist() == [14, 12, 0] and np.isnan(series.rms_px[2])
    assert len(series_against_pose([], T_ref)) == 0


def test_targets_from_pose_by_hand() -> None:
    camera = CameraModel(np.array([[1000.0, 0, 480], [0, 1000.0, 270], [0, 0, 1]]), np.zeros(5), (960, 540))
    vessel = read_vessel_like({"name": "v", "targets": [{"name": "p", "kind": "points", "points": {
        "a": [0, 0, 2], "b": [0.2, 0, 2], "c": [0, -0.1, 2], "d": [0.1, 0.1, 4]}}]})
    xy = targets_from_pose(camera, vessel, np.eye(4))["p"]
    np.testing.assert_allclose([xy["a"], xy["b"], xy["c"], xy["d"]],
                               [[480, 270], [580, 270], [480, 220], [505, 295]])


def read_vessel_like(d: dict):  # noqa: ANN201
    from vesselmotion.formats.vessel import vessel_from_dict

    return vessel_from_dict(d)


def test_index_stream_counts_frames_and_keyframes(small_clip, tmp_path) -> None:  # noqa: ANN001
    index = index_stream(small_clip.video)
    assert (index.n_frames, index.keyframes, index.fps, index.constant_rate) == (50, (0,), 25.0, True)
    text = tmp_path / "a.txt"
    text.write_text("hello")
    with pytest.raises(VideoOpenError, match="cannot be opened as a video"):
        index_stream(text)


def test_video_frames_from_the_middle(small_clip) -> None:  # noqa: ANN001
    frames = list(video_frames(small_clip.video, 25.0, 10, 15))
    assert [f.index for f in frames] == [10, 11, 12, 13, 14]
    np.testing.assert_allclose([f.t_s for f in frames], np.arange(10, 15) / 25.0, atol=1e-9)
    assert list(video_frames(small_clip.video, 25.0, 50, None)) == []


@pytest.fixture(scope="module")
def clip_parts(small_clip):  # noqa: ANN001, ANN201
    """(camera, vessel, seed, reference, CLI records) of the small clip."""
    camera, vessel = read_camera(small_clip.camera), read_vessel(small_clip.vessel)
    seed = read_seed(small_clip.seed, vessel)
    with open_source(small_clip.video) as source:
        records = list(measure_frames(source, camera, vessel, seed))
    reference = find_reference(video_frames(small_clip.video, 25.0, 0, None), camera, vessel, seed)
    return camera, vessel, seed, reference, records


def _opener(clip):  # noqa: ANN001, ANN202
    return lambda first, end: video_frames(clip.video, 25.0, first, end)


def test_the_reference_is_the_clis_first_pose(clip_parts) -> None:  # noqa: ANN001
    *_, reference, records = clip_parts
    assert reference.frame == 0
    assert np.array_equal(reference.T_cam_from_vessel, records[0].T_cam_from_vessel)


def test_a_range_holding_the_reference_is_the_cli_bit_for_bit(small_clip, clip_parts) -> None:  # noqa: ANN001
    camera, vessel, seed, reference, records = clip_parts
    ctx = RangeContext(camera, vessel, seed, reference)
    got = list(measure_range(ctx, _opener(small_clip), 0, 12))
    assert [r.index for r in got] == list(range(12))
    for a, b in zip(got, records):
        assert np.array_equal(a.T_cam_from_vessel, b.T_cam_from_vessel)


def _motions(records, reference):  # noqa: ANN001, ANN202
    return series_against_pose(records, reference.T_cam_from_vessel).motions


def test_a_later_range_starts_by_detection_within_the_tracking_noise(small_clip, clip_parts) -> None:  # noqa: ANN001
    camera, vessel, seed, reference, records = clip_parts
    got = list(measure_range(RangeContext(camera, vessel, seed, reference), _opener(small_clip), 30, 40))
    assert [r.index for r in got] == list(range(30, 40)) and {r.status for r in got} == {"ok"}
    d = np.abs(_motions(got, reference) - _motions(records, reference)[30:40])
    assert d[:, :3].max() <= NOISE_M and d[:, 3:].max() <= NOISE_DEG


def test_without_detection_a_near_range_overlaps_from_the_reference(small_clip, clip_parts) -> None:  # noqa: ANN001
    camera, vessel, seed, reference, records = clip_parts
    # No labelling can pass a 1e-6 px limit: detection always fails, the overlap decides.
    blind = DetectConfig(labelling=LabellingConfig(max_rms_px=1e-6))
    ctx = RangeContext(camera, vessel, seed, reference, detect=blind, overlap_frames=25)
    got = list(measure_range(ctx, _opener(small_clip), 10, 20))
    assert [r.index for r in got] == list(range(10, 20))
    for a, b in zip(got, records[10:20]):  # tracked from frame 0 exactly as the CLI did
        assert np.array_equal(a.T_cam_from_vessel, b.T_cam_from_vessel)


def test_without_detection_a_far_range_starts_from_the_reference_pose(small_clip, clip_parts) -> None:  # noqa: ANN001
    camera, vessel, seed, reference, records = clip_parts
    blind = DetectConfig(labelling=LabellingConfig(max_rms_px=1e-6))
    ctx = RangeContext(camera, vessel, seed, reference, detect=blind, overlap_frames=5)
    got = list(measure_range(ctx, _opener(small_clip), 40, 45))
    assert [r.index for r in got] == list(range(40, 45)) and {r.status for r in got} == {"ok"}
    d = np.abs(_motions(got, reference) - _motions(records, reference)[40:45])
    assert d[:, :3].max() <= NOISE_M and d[:, 3:].max() <= NOISE_DEG


def _blank(first: int, end: int | None, decodable: bool = True):  # noqa: ANN202
    for i in range(first, end if end is not None else first + 5):
        image = np.zeros((540, 960), np.uint8) if decodable else None
        yield Frame(i, i / 25.0, image, "ok" if decodable else "decode_error")


def test_a_range_that_cannot_start_says_why_each_way_failed(clip_parts) -> None:  # noqa: ANN001
    camera, vessel, seed, reference, _records = clip_parts
    ctx = RangeContext(camera, vessel, seed, reference, overlap_frames=5)
    with pytest.raises(TrackingError) as err:
        list(measure_range(ctx, _blank, 30, 35))
    text = str(err.value)
    assert text.startswith("the range from frame 30 could not be started: detection at frame 30: ")
    assert "overlap by detection at frame 25: " in text and "the reference pose as prediction: " in text


def test_ranges_without_images_or_before_the_seed_keep_their_status(clip_parts) -> None:  # noqa: ANN001
    camera, vessel, seed, reference, _records = clip_parts
    later = RangeContext(camera, vessel, seed, reference)
    undecodable = list(measure_range(later, lambda a, b: _blank(a, b, False), 30, 33))
    assert [(r.index, r.status) for r in undecodable] == [(i, "decode_error") for i in (30, 31, 32)]
    seeded_late = RangeContext(camera, vessel, Seed(8, seed.targets), replace(reference, frame=8))
    early = list(measure_range(seeded_late, _blank, 0, 4))
    assert [r.status for r in early] == ["before_seed"] * 4
    assert list(measure_range(later, lambda a, b: iter(()), 30, 40)) == []


def _variable_rate_clip(path):  # noqa: ANN001, ANN202
    """40 tiny frames: 20 at 25 frames/s, then 20 at ~14 frames/s (timestamps in ms)."""
    from fractions import Fraction

    import av

    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=25, options={"g": "5"})
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        stream.codec_context.time_base = Fraction(1, 1000)
        t_ms = 0
        for k in range(40):
            frame = av.VideoFrame.from_ndarray(np.full((48, 64), 7 * k % 255, np.uint8), format="gray")
            frame.pts, frame.time_base = t_ms, Fraction(1, 1000)
            for packet in stream.encode(frame):
                out.mux(packet)
            t_ms += 40 if k < 20 else 70
        for packet in stream.encode():
            out.mux(packet)
    return path


def test_a_variable_rate_video_is_not_split(tmp_path) -> None:  # noqa: ANN001
    clip = _variable_rate_clip(tmp_path / "vfr.mkv")
    index = index_stream(clip)
    assert (index.n_frames, index.constant_rate) == (40, False)
    assert [f.index for f in video_frames(clip, index.fps, 0, None)] == list(range(40))
    with pytest.raises(VideoOpenError, match="variable-rate video cannot be split"):
        list(video_frames(clip, index.fps, 25, None))
