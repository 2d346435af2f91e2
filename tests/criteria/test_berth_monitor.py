"""A berth's monitor on synthetic motion series: exact transitions, computed by hand.

The heave record is zero except for single-sample spikes. With a window of 10 s the
windowed peak-to-peak at time t is the largest spike in (t - 10, t], so the statistic is a
staircase whose steps (and hence every transition) can be worked out on paper.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vesselmotion.criteria import (AlarmSettings, BerthConfig, BerthMonitor, CriteriaError,
                                   berth_criteria, find_preset)
from vesselmotion.motion.series import DOFS, MotionSeries

# Heave 1.0 m peak-to-peak -> warning at 0.8, alarm cleared below 0.9, warning below 0.72.
SETTINGS = AlarmSettings(warning_fraction=0.8, hold_s=3.0, clear_hold_s=4.0, hysteresis=0.1,
                         no_data_timeout_s=5.0, window_s=10.0, min_coverage=0.8)
SPIKES_M = {10: 0.85, 15: 0.85, 20: 0.85, 22: 1.2, 28: 0.92, 33: 0.75, 75: 1.5}
SHORT_GAP = (50, 51)          # lost frames, shorter than the timeout
LONG_GAP = range(60, 71)      # lost frames t = 60 .. 70
N_SECONDS = 91

# Worked out from SPIKES_M (prototype seconds, 1-s frames, a value needs 8 finite samples):
#  t=7   first full-enough window, statistic 0              no_data -> normal
#  t=10  0.85 >= 0.8 begins; held 3 s at t=13               normal  -> warning
#  t=22  1.2 >= 1.0 begins; held 3 s at t=25                warning -> alarm
#  t=32..37  0.92 (spike 28): below 1.0 but not below 0.9   (hysteresis: stays alarm)
#  t=38  0.75 (spike 33) < 0.9 begins; held 4 s at t=42     alarm   -> warning
#  t=43  0 < 0.72 begins; held 4 s at t=47                  warning -> normal
#  t=50, 51 lost: 2 s < timeout, windows still 8/10 full    (nothing)
#  t=64  last measurement t=59, 5 s ago                     normal  -> no_data
#  t=78  window (68, 78] has 8 measured samples, max 1.5    no_data -> alarm
#  t=85  spike 75 has left; 0 < 0.72 held 4 s at t=89       alarm   -> normal
HEAVE_EXPECTED = [(7, "no_data", "normal", 0.0), (13, "normal", "warning", 0.85),
                  (25, "warning", "alarm", 1.2), (42, "alarm", "warning", 0.75),
                  (47, "warning", "normal", 0.0), (64, "normal", "no_data", None),
                  (78, "no_data", "alarm", 1.5), (89, "alarm", "normal", 0.0)]
# The other DOFs stay at zero: they only follow the data coming and going.
OTHERS_EXPECTED = [(7, "no_data", "normal", 0.0), (64, "normal", "no_data", None),
                   (78, "no_data", "normal", 0.0)]


def _criteria():
    # Container vessels at 100 % efficiency, with this berth's own heave limit of 1.0 m.
    return berth_criteria(find_preset("Container vessels", "100% efficiency"), {"heave": 1.0})


def _prototype_record() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(float(N_SECONDS))
    motions = np.zeros((N_SECONDS, 6))
    for second, height in SPIKES_M.items():
        motions[second, 2] = height
    motions[list(SHORT_GAP)] = np.nan
    motions[list(LONG_GAP)] = np.nan
    return t, motions


@pytest.mark.parametrize(("scale", "clock_s"), [(1.0, 0.0), (64.0, 0.0), (1.0, 1_780_000_000.0)],
                         ids=["prototype", "model-1:64", "unix-clock"])
def test_synthetic_record_gives_exactly_the_hand_worked_transitions(scale: float,
                                                                     clock_s: float) -> None:
    # At 1:64 the same physics is a record 8x faster (sqrt 64) with heave 64x smaller; the
    # transitions come at the model's times t/8 with the same prototype values. On a live
    # source's Unix clock (t ~ 1.78e9 s) nothing may move either.
    t_proto, motions = _prototype_record()
    t = clock_s + t_proto / math.sqrt(scale)
    model = motions.copy()
    model[:, :3] /= scale
    monitor = BerthMonitor(BerthConfig("B7", _criteria(), SETTINGS, scale=scale))
    events = [e for ti, row in zip(t, model) for e in monitor.push(ti, row)]

    heave = [((e.at - clock_s) * math.sqrt(scale), e.from_state, e.to_state, e.value)
             for e in events if e.dof == "heave"]
    assert heave == [(float(a), f, to, v if v is None else pytest.approx(v))
                     for a, f, to, v in HEAVE_EXPECTED]
    for dof in ("surge", "sway", "roll", "pitch", "yaw"):
        got = [((e.at - clock_s) * math.sqrt(scale), e.from_state, e.to_state, e.value)
               for e in events if e.dof == dof]
        assert got == [(float(a), f, to, v) for a, f, to, v in OTHERS_EXPECTED], dof
    alarm = next(e for e in events if e.to_state == "alarm")
    assert (alarm.berth, alarm.criterion, alarm.statistic, alarm.threshold) == \
        ("B7", 1.0, "peak_to_peak", 1.0)
    sway = next(e for e in events if e.dof == "sway")
    assert (sway.statistic, sway.criterion) == ("zero_to_peak", 0.6)
    assert monitor.states == {d: "normal" for d in DOFS}


def test_a_1_to_100_model_is_judged_at_prototype_scale() -> None:
    # 1:100 model, 10 frames a model second. Heave: a sine of 5 mm amplitude (10 mm peak to
    # peak) and 0.8 s period (the frames hit its crests) = 1.0 m peak-to-peak prototype.
    # A 600-s prototype window is 60 model seconds; 80 % of it = 480 frames, so the first
    # value comes at frame 479 (t = 47.9 model s = 479 prototype s).
    t = np.arange(700) / 10.0
    motions = np.zeros((700, 6))
    motions[:, 2] = 0.005 * np.sin(2 * np.pi * t / 0.8)
    settings = AlarmSettings(window_s=600.0, min_coverage=0.8)
    for heave_limit, state in ((0.8, "alarm"), (1.2, "warning"), (1.3, "normal")):
        criteria = berth_criteria(None, {"heave": heave_limit})
        monitor = BerthMonitor(BerthConfig("lab", criteria, settings, scale=100))
        events = [e for ti, row in zip(t, motions) for e in monitor.push(ti, row)]
        first = events[0]
        assert first.at == pytest.approx(47.9)
        assert (first.from_state, first.to_state) == ("no_data", state)
        assert first.value == pytest.approx(1.0, abs=1e-9)      # metres, prototype
        assert len(events) == 1  # steady motion: nothing else happens


def test_run_on_a_series_treats_bad_frames_as_lost() -> None:
    t, motions = _prototype_record()
    status = tuple("lost" if np.isnan(row).all() else "ok" for row in motions)
    # Frames marked lost but with numbers in them must not count as measured.
    motions = np.nan_to_num(motions, nan=5.0)
    series = MotionSeries(t_s=t, frame=np.arange(len(t)), motions=motions,
                          rms_px=np.full(len(t), 0.1), n_points=np.full(len(t), 8), status=status,
                          meta={"scale": "model"})
    monitor = BerthMonitor(BerthConfig("B7", {"heave": _criteria()["heave"]}, SETTINGS))
    events = monitor.run(series)
    assert [(e.at, e.to_state) for e in events] == [(float(a), to) for a, _, to, _ in HEAVE_EXPECTED]


def test_empty_series_and_prototype_marked_series() -> None:
    monitor = BerthMonitor(BerthConfig("B7", _criteria(), SETTINGS, scale=50))
    empty = MotionSeries(t_s=[], frame=[], motions=np.empty((0, 6)), rms_px=[], n_points=[],
                         status=(), meta={})
    assert monitor.run(empty) == []
    marked = MotionSeries(t_s=[0.0], frame=[0], motions=np.zeros((1, 6)), rms_px=[0.1],
                          n_points=[8], status=("ok",), meta={"scale": "prototype (1:50 Froude)"})
    with pytest.raises(CriteriaError, match="scale it twice"):
        monitor.run(marked)


def test_live_source_that_stops_goes_to_no_data_on_tick() -> None:
    monitor = BerthMonitor(BerthConfig("B7", {"heave": _criteria()["heave"]}, SETTINGS))
    for k in range(10):
        monitor.push(float(k), np.zeros(6))
    assert monitor.states == {"heave": "normal"}
    assert monitor.tick(13.9) == []
    [event] = monitor.tick(14.0)  # last sample t=9, timeout 5 s
    assert (event.dof, event.from_state, event.to_state, event.at) == ("heave", "normal", "no_data", 14.0)


def test_restart_resumes_stored_states_and_acknowledges() -> None:
    criteria = _criteria()
    monitor = BerthMonitor(BerthConfig("B7", criteria, SETTINGS), states={"heave": "alarm"})
    assert monitor.states["heave"] == "alarm" and monitor.states["surge"] == "no_data"
    ack = monitor.acknowledge("heave", "ops-1", "lines doubled", 3.0)
    assert (ack.state, ack.by, ack.transition_at) == ("alarm", "ops-1", None)
    with pytest.raises(CriteriaError, match="no criterion for 'swell'"):
        monitor.acknowledge("swell", "ops-1", "x", 3.0)
    with pytest.raises(CriteriaError, match="without a criterion: yaw"):
        BerthMonitor(BerthConfig("B7", {"heave": criteria["heave"]}, SETTINGS), states={"yaw": "normal"})


def test_bad_config() -> None:
    with pytest.raises(ValueError, match="scale"):
        BerthConfig("B7", _criteria(), SETTINGS, scale=0)
    with pytest.raises(CriteriaError, match="criterion of 'heave'"):
        BerthConfig("B7", {"roll": _criteria()["heave"]})
    monitor = BerthMonitor(BerthConfig("B7", _criteria(), SETTINGS))
    with pytest.raises(CriteriaError, match="6 motions"):
        monitor.push(0.0, [0.0, 0.0])
