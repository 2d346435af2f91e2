"""Unaided marker detection and marker tracking, against the renderer's ground truth."""

from dataclasses import replace

import numpy as np
import pytest

from vesselmotion.errors import TrackingError
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.pipeline import measure_source, series_from_records
from vesselmotion.ingest.sources import open_source
from vesselmotion.synth.markers import marker_target
from vesselmotion.vision.detect_markers import MarkerDetectConfig, detect_markers
from vesselmotion.vision.tracker import VesselTracker


def _first_frame(clip):
    with open_source(clip.video) as src:
        return next(iter(src)).image


def _truth_xy(clip, frame: int) -> dict:
    truth = np.load(clip.folder / "truth_points.npz")
    return {(t, p): truth["xy_px"][frame, i] for i, (t, p) in enumerate(zip(truth["targets"], truth["points"]))}


def test_markers_are_found_and_named_unaided(marker_clip):
    camera, vessel = read_camera(marker_clip.camera), read_vessel(marker_clip.vessel)
    found = detect_markers(_first_frame(marker_clip), camera, vessel)
    assert set(found.targets) == {"marker_fwd", "marker_mid", "marker_aft"}
    truth = _truth_xy(marker_clip, 0)
    err = [np.linalg.norm(xy - truth[(t, p)]) for t, pts in found.targets.items() for p, xy in pts.items()]
    assert len(err) == 12 and max(err) < 2.5  # pixel-level: a seed, refined by the tracker
    T_true = np.load(marker_clip.folder / "truth_points.npz")["T_cam_from_vessel"][0]
    assert np.linalg.norm(found.T_cam_from_vessel[:3, 3] - T_true[:3, 3]) < 0.05  # 1.5 % of 3.2 m


def test_the_tracker_refines_marker_corners_to_subpixel(marker_clip):
    camera, vessel = read_camera(marker_clip.camera), read_vessel(marker_clip.vessel)
    image = _first_frame(marker_clip)
    seed = detect_markers(image, camera, vessel).targets
    m = VesselTracker(camera, vessel).initialise(image, seed)
    assert m.status == "ok" and m.n_points == 12
    truth = _truth_xy(marker_clip, 0)
    refined = [np.linalg.norm(o.xy_px - truth[(o.target, o.name)]) for o in m.points]
    detected = [np.linalg.norm(xy - truth[(t, p)]) for t, pts in seed.items() for p, xy in pts.items()]
    assert np.median(refined) < 0.15 < np.median(detected) + 0.15
    assert all(0 < o.sigma_px < 1 for o in m.points)


def test_unaided_marker_clip_matches_the_truth(marker_clip):
    camera, vessel = read_camera(marker_clip.camera), read_vessel(marker_clip.vessel)
    with open_source(marker_clip.video) as src:
        records = measure_source(src, camera, vessel, None)
    assert all(r.status == "ok" for r in records)
    series = series_from_records(records)
    truth = read_motions(marker_clip.truth)
    err = series.motions - truth.motions
    rmse = np.sqrt(np.mean(err**2, axis=0))
    # 720p, 2 s (50 frames): m and deg; a sanity bound, the figures are `bench accuracy`'s.
    assert np.all(rmse[:3] < 2e-3) and np.all(rmse[3:] < 0.15)


def test_a_vessel_without_markers_is_refused(marker_clip):
    camera, vessel = read_camera(marker_clip.camera), read_vessel(marker_clip.vessel)
    cubes_only = replace(vessel, targets=tuple(replace(t, kind="points") for t in vessel.targets))
    with pytest.raises(TrackingError, match="no aruco target"):
        detect_markers(_first_frame(marker_clip), camera, cubes_only)


def test_too_few_markers_in_view_names_what_was_sought(marker_clip):
    camera, vessel = read_camera(marker_clip.camera), read_vessel(marker_clip.vessel)
    blank = np.full_like(_first_frame(marker_clip), 128)
    with pytest.raises(TrackingError, match=r"found 0 .*need 2.*marker_fwd \(DICT_4X4_50 id 1\)"):
        detect_markers(blank, camera, vessel)


def test_a_marker_that_disagrees_with_the_others_is_dropped(marker_clip):
    camera, vessel = read_camera(marker_clip.camera), read_vessel(marker_clip.vessel)
    # vessel.json misplaces marker_mid by 0.3 m: its corners cannot fit one rigid pose with
    # the other two, so it is left out rather than bending the pose.
    mid = vessel.target("marker_mid")
    moved = marker_target("marker_mid", mid.dictionary, mid.marker_id, float(mid.size_m[0]),
                          mid.position_m + [0.3, 0.0, 0.0], mid.rpy_deg)
    wrong = replace(vessel, targets=tuple(moved if t.name == "marker_mid" else t for t in vessel.targets))
    found = detect_markers(_first_frame(marker_clip), camera, wrong, MarkerDetectConfig(max_rms_px=2.0))
    assert set(found.targets) == {"marker_fwd", "marker_aft"}
