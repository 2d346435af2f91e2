"""The UKC alarm through the pure machine: the heeling box barge of tests/ukc_alarm_support.py
(its transitions worked out by hand there) at full size and as a 1:100 model, the levels
on their own, restarts, acknowledgements and bad inputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ukc_alarm_support import EXPECTED, N, SETTINGS, UKC, roll_deg

from vesselmotion.analysis.ukc import HullGeometry, UkcInputs
from vesselmotion.criteria import (AlarmSettings, BerthConfig, BerthMonitor, CriteriaError,
                                   UkcConfig, UkcCriterion, UkcMachine)


def motions() -> np.ndarray:
    """(N, 6) motions: the roll of the table, NaN where lost (angles are the same at any scale)."""
    out = np.zeros((N, 6))
    out[:, 3] = [roll_deg(i) for i in range(N)]
    out[np.isnan(out[:, 3])] = np.nan
    return out


def barge(scale: float = 1.0) -> UkcConfig:
    hull = HullGeometry(length_m=60.0 / scale, beam_m=20.0 / scale, kg_m=5.0 / scale)
    return UkcConfig(UkcInputs(7.0 / scale, 5.0 / scale, hull), threshold_m=1.0 / scale, tide_m=0.0)


def test_the_table_values_are_the_ones_the_thresholds_are_between() -> None:
    # The hand-worked values sit where the table says (not at a boundary).
    assert UKC[1.0] == pytest.approx(1.8262, abs=1e-4) and UKC[1.0] >= 1.65
    assert UKC[3.0] == pytest.approx(1.4835, abs=1e-4) and 1.0 < UKC[3.0] < 1.5
    assert UKC[-6.0] == pytest.approx(0.9821, abs=1e-4) and UKC[-6.0] < 1.0
    assert UKC[5.0] == pytest.approx(1.1475, abs=1e-4) and 1.1 <= UKC[5.0] < 1.5


def _check(events, time_of) -> None:  # noqa: ANN001
    got = [(e.at, e.from_state, e.to_state, e.value, e.threshold) for e in events]
    assert len(got) == len(EXPECTED), got
    for g, (i, f, t, v, th) in zip(got, EXPECTED):
        assert g[0] == pytest.approx(time_of(i), abs=1e-6) and g[1:3] == (f, t), (g, i)
        for a, b in ((g[3], v), (g[4], th)):
            assert (a is None and b is None) or a == pytest.approx(b, rel=1e-9), (g, i)
    assert {(e.dof, e.statistic, e.criterion) for e in events} == {("ukc", "minimum", 1.0)}


def test_a_heeling_barge_gives_exactly_the_hand_worked_transitions() -> None:
    monitor = BerthMonitor(BerthConfig("Q1", {}, SETTINGS, 1.0, 1.0, barge()))
    events = [e for i, row in enumerate(motions()) for e in monitor.push(float(i), row)]
    _check(events, float)
    assert monitor.states == {"ukc": "normal"}


def test_a_1_to_100_model_of_the_barge_gives_the_same_prototype_transitions() -> None:
    # Lengths /100 (threshold 0.01 m), times /10 (a sample every 0.1 s): the transitions
    # come at i / 10 s with prototype values, the margin stays 0.5 prototype metres.
    scale = 100.0
    monitor = BerthMonitor(BerthConfig("Q1", {}, SETTINGS, scale, 0.1, barge(scale)))
    model = motions()
    events = [e for i, row in enumerate(model) for e in monitor.push(i / 10, row)]
    _check(events, lambda i: i / 10)


def test_motion_criteria_and_ukc_are_judged_side_by_side() -> None:
    from vesselmotion.criteria import Criterion

    roll = {"roll": Criterion("roll", 20.0, "peak_to_peak")}
    monitor = BerthMonitor(BerthConfig("Q1", roll, SETTINGS.replace(window_s=60.0), 1.0, 1.0, barge()))
    for i, row in enumerate(motions()[:48]):
        monitor.push(float(i), row)
    assert monitor.states == {"roll": "normal", "ukc": "normal"}
    assert monitor.tick(47.0 + 60.0) and monitor.states == {"roll": "no_data", "ukc": "no_data"}


def test_a_restarted_machine_resumes_and_acknowledges() -> None:
    monitor = BerthMonitor(BerthConfig("Q1", {}, SETTINGS, 1.0, 1.0, barge()), {"ukc": "alarm"})
    ack = monitor.acknowledge("ukc", "op@example.org", "pilot informed", 1.0)
    assert (ack.dof, ack.state, ack.transition_at) == ("ukc", "alarm", None)
    with pytest.raises(CriteriaError, match="without a criterion"):
        BerthMonitor(BerthConfig("Q1", {}, SETTINGS, 1.0, 1.0, None), {"ukc": "alarm"})


def test_levels_mirror_the_motion_rule_on_the_safe_side() -> None:
    # No holds: each value decides at once. T = 2, margin 1, h = 0.25: warning below 3,
    # alarm below 2; alarm clears at >= 2.5, warning at >= 3.75.
    machine = UkcMachine("Q1", UkcCriterion(2.0, 1.0),
                         AlarmSettings(hold_s=0.0, clear_hold_s=0.0, hysteresis=0.25))
    seen = []
    for t, u in enumerate([5.0, 3.0, 2.999, 2.0, 1.999, 2.49, 2.5, 3.74, 3.75]):
        event = machine.update(float(t), u)
        seen.append(machine.state if event else "")
    assert seen == ["normal", "", "warning", "", "alarm", "", "warning", "", "normal"]


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"limit": 0.0, "margin_m": 0.5}, "threshold must be a finite number > 0"),
    ({"limit": 1.0, "margin_m": -1.0}, "warning margin must be a finite number > 0"),
])
def test_bad_criteria_are_refused_with_the_reason(kwargs, words) -> None:  # noqa: ANN001
    with pytest.raises(CriteriaError, match=words):
        UkcCriterion(**kwargs)


def test_a_tide_series_that_does_not_cover_a_sample_makes_it_unmeasured() -> None:
    hull = HullGeometry(60.0, 20.0, 5.0)
    config = UkcConfig(UkcInputs(6.0, 5.0, hull), 1.0, None, (0.0, 100.0), (1.0, 2.0))
    assert config.ukc_m(50.0, np.zeros(6)) == pytest.approx(6.0 + 1.5 - 5.0)
    assert math.isnan(config.ukc_m(150.0, np.zeros(6)))
    with pytest.raises(CriteriaError, match="one of them"):
        UkcConfig(UkcInputs(6.0, 5.0, hull), 1.0, 1.0, (0.0, 100.0), (1.0, 2.0))
    with pytest.raises(CriteriaError, match="ukc_warning_margin_m must be > 0 m"):
        AlarmSettings(ukc_warning_margin_m=0.0)
