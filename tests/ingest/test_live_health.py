"""A live stream whose two targets come to disagree: frames become gaps, tracking is kept."""

from dataclasses import replace

from synth_clips import SHIFTED_CLIP_FPS, SHIFTED_CLIP_SHIFT_AT_S

from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.live_measure import LiveMeasurer, LiveSetup
from vesselmotion.ingest.sources import open_source
from vesselmotion.vision.target_health import HealthConfig
from vesselmotion.vision.tracker import STATUS_TARGETS_DISAGREE, TrackerConfig


def test_disagreeing_targets_are_gaps_and_do_not_restart_the_search(shifted_clip):
    camera, seed = read_camera(shifted_clip.camera), read_seed(shifted_clip.seed)
    vessel = read_vessel(shifted_clip.vessel)
    # Two targets: the moved cube and the bridge. Which of them moved cannot be told.
    two = ("cube_aft", "bridge")
    vessel = replace(vessel, targets=tuple(t for t in vessel.targets if t.name in two))
    setup = LiveSetup(camera, vessel, {k: v for k, v in seed.targets.items() if k in two},
                      tracker=TrackerConfig(health=HealthConfig(baseline_frames=50, window_frames=25)),
                      reacquire_after_frames=5)
    measurer = LiveMeasurer(setup)
    with open_source(shifted_clip.video) as src:
        statuses = [measurer.measure(f.image).status for f in src]
    at = int(SHIFTED_CLIP_SHIFT_AT_S * SHIFTED_CLIP_FPS)
    assert set(statuses[:at]) == {"ok"}
    first = statuses.index(STATUS_TARGETS_DISAGREE)
    assert at < first <= at + 25
    # From then on every frame is a gap, never a number: a re-acquisition (after 5 lost
    # frames) would have forgotten the baseline and measured with the moved cube again.
    assert set(statuses[first + 1:]) == {STATUS_TARGETS_DISAGREE}
