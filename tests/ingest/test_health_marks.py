"""Frames before a target-health event are marked, counting only frames the monitor saw."""

import numpy as np

from vesselmotion.ingest.pipeline import ONSET_MARGIN_FRAMES, FrameRecord, mark_before_health_events
from vesselmotion.vision.target_health import HealthEvent
from vesselmotion.vision.tracker import STATUS_TARGETS_DISAGREE


def _rec(i, status="ok", seen=True, event=None):
    T = np.eye(4) if status == "ok" else None
    return FrameRecord(i, i / 25, status, T, 0.1, 12, {}, {"a": "ok", "b": "ok"} if seen else {}, event)


def test_the_frames_since_the_estimated_start_are_marked_and_nothing_is_lost():
    records = [_rec(i) for i in range(40)]
    records[12] = _rec(12, "lost", seen=False)  # not seen by the monitor: not counted, not marked
    records[30] = _rec(30, event=HealthEvent("disagree", ("a", "b"), 700.0, began_updates_ago=6))
    out = list(mark_before_health_events(records, hold=20))
    assert [r.index for r in out] == list(range(40))  # every record, in order, once
    marked = [r.index for r in out if r.status == STATUS_TARGETS_DISAGREE]
    # 6 monitored frames before frame 30, plus the margin, walking back over seen frames only.
    assert marked == list(range(30 - 6 - ONSET_MARGIN_FRAMES, 30))
    assert all(r.T_cam_from_vessel is None for r in out if r.index in marked)
    assert out[12].status == "lost"
    assert out[30].status == "ok"  # the event's own frame is judged by the tracker


def test_a_start_further_back_than_the_hold_marks_only_what_is_still_held():
    records = [_rec(i) for i in range(30)]
    records[25] = _rec(25, event=HealthEvent("loose", ("a",), 900.0, began_updates_ago=40))
    out = list(mark_before_health_events(records, hold=5))
    assert [r.index for r in out if r.status == STATUS_TARGETS_DISAGREE] == [20, 21, 22, 23, 24]
    assert len(out) == 30
