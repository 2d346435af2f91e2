"""The tracker on a rendered clip in which one cube is knocked 5 mm (along the vessel) out of place."""

import numpy as np
from synth_clips import SHIFTED_CLIP_FPS as FPS
from synth_clips import SHIFTED_CLIP_SHIFT_AT_S as SHIFT_AT_S

from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.pipeline import measure_source, series_from_records
from vesselmotion.ingest.sources import open_source
from vesselmotion.vision.target_health import HealthConfig
from vesselmotion.vision.tracker import STATUS_TARGETS_DISAGREE, TrackerConfig


def _run(clip, health: HealthConfig):
    camera, vessel, seed = read_camera(clip.camera), read_vessel(clip.vessel), read_seed(clip.seed)
    with open_source(clip.video) as src:
        records = measure_source(src, camera, vessel, seed, TrackerConfig(health=health))
    return records, series_from_records(records), read_motions(clip.truth)


def test_the_moved_cube_is_flagged_left_out_and_the_motions_recover(shifted_clip):
    health = HealthConfig(baseline_frames=50, window_frames=25)
    records, series, truth = _run(shifted_clip, health)
    at = int(SHIFT_AT_S * FPS)
    loose = [r for r in records if r.health_event is not None and r.health_event.state == "loose"]
    assert [r.health_event.targets for r in loose] == [("cube_aft",)]
    flagged = loose[0].index
    assert at <= flagged <= at + 2 * health.window_frames
    assert all(r.health_event is None for r in records if r.index < at)  # nothing before the move
    assert records[-1].target_states["cube_aft"] == "excluded"
    # From the move to the verdict the frames carry it: all are marked, none reported ok
    # (the first event reaches back to where the move began).
    assert {r.status for r in records[at:flagged + 1]} == {STATUS_TARGETS_DISAGREE}
    assert records[at - 5].status == "ok"
    # After the verdict the motions are as good as before the move, against the truth.
    err = (series.motions - truth.motions)[:, :3]
    before = np.sqrt(np.nanmean(err[10:at] ** 2))
    after = np.sqrt(np.nanmean(err[flagged + 2:] ** 2))
    assert after < max(2 * before, 1.0e-3)

    # Without target health the joint solve absorbs the move: the same frames go wrong.
    _, series_off, _ = _run(shifted_clip, HealthConfig(enabled=False))
    err_off = (series_off.motions - truth.motions)[:, :3]
    assert np.sqrt(np.nanmean(err_off[flagged + 2:] ** 2)) > 2 * after
