"""The alarm state machine fed hand-chosen statistics: holds, hysteresis, no_data, acks."""

from __future__ import annotations

import math

import pytest

from vesselmotion.criteria import AlarmMachine, AlarmSettings, CriteriaError, Criterion

HEAVE = Criterion("heave", 1.0, "peak_to_peak")
# warn at 0.8, alarm at 1.0; warning clears below 0.72, alarm below 0.9
SETTINGS = AlarmSettings(warning_fraction=0.8, hold_s=3.0, clear_hold_s=2.0, hysteresis=0.1,
                         no_data_timeout_s=5.0)


def _run(machine: AlarmMachine, values: dict[float, float | None],
         measured: set[float] | None = None) -> list[tuple]:
    out = []
    for t, v in sorted(values.items()):
        event = machine.update(t, v, measured=measured is None or t in measured)
        if event is not None:
            out.append((event.at, event.from_state, event.to_state, event.value, event.threshold))
    return out


def _series(*spans: tuple[float, float, float | None]) -> dict[float, float | None]:
    """{t: value} for 1-s samples: spans of (first t, last t, value)."""
    return {float(t): v for a, b, v in spans for t in range(int(a), int(b) + 1)}


def test_defaults() -> None:
    s = AlarmSettings()
    assert (s.warning_fraction, s.window_s, s.min_coverage) == (0.8, 600.0, 0.8)


def test_first_value_leaves_no_data_at_once_then_holds_apply() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    assert m.state == "no_data"
    # 0.85 from t=2 -> warning at 5 (held 3 s); 1.05 from t=6 -> alarm at 9.
    events = _run(m, _series((0, 1, 0.1), (2, 5, 0.85), (6, 12, 1.05)))
    assert events == [(0.0, "no_data", "normal", 0.1, 0.8),
                      (5.0, "normal", "warning", 0.85, 0.8),
                      (9.0, "warning", "alarm", 1.05, 1.0)]


def test_excursions_shorter_than_the_hold_change_nothing() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    # Above 0.8 for 3 samples (t=1..3: held only 2 s), twice, with a dip in between.
    events = _run(m, _series((0, 0, 0.0), (1, 3, 1.2), (4, 4, 0.5), (5, 7, 0.9), (8, 9, 0.0)))
    assert events == [(0.0, "no_data", "normal", 0.0, 0.8)]


def test_step_straight_to_alarm_and_straight_back() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    events = _run(m, _series((0, 0, 0.0), (1, 6, 2.0), (7, 12, 0.1)))
    assert events == [(0.0, "no_data", "normal", 0.0, 0.8),
                      (4.0, "normal", "alarm", 2.0, 1.0),
                      (9.0, "alarm", "normal", 0.1, pytest.approx(0.72))]


def test_hysteresis_band_holds_the_level() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS, state="alarm")
    # 0.95 and 0.91 are below the criterion but above 0.9: still alarm after 10 s;
    # 0.85 (< 0.9, >= 0.72) from t=10 -> warning at 12; 0.75 keeps warning; 0.7 from 20 -> normal at 22.
    events = _run(m, _series((0, 4, 0.95), (5, 9, 0.91), (10, 15, 0.85), (16, 19, 0.75), (20, 23, 0.7)))
    assert events == [(12.0, "alarm", "warning", 0.85, pytest.approx(0.9)),
                      (22.0, "warning", "normal", 0.7, pytest.approx(0.72))]


def test_a_missing_value_breaks_the_hold() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS, state="normal")
    values = _series((0, 2, 1.5), (4, 7, 1.5))
    values[3.0] = None  # window too thin at t=3: the streak restarts at 4 -> alarm at 7
    assert _run(m, values) == [(7.0, "normal", "alarm", 1.5, 1.0)]


def test_measurement_lost_longer_than_the_timeout() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    values = _series((0, 20, 0.2))
    measured = {float(t) for t in range(0, 21) if not 6 <= t <= 14}
    # last measurement t=5, timeout 5 s -> no_data at t=10 (although the statistic still has
    # a value); measured again from 15 -> the first update then returns to normal.
    assert _run(m, values, measured) == [(0.0, "no_data", "normal", 0.2, 0.8),
                                         (10.0, "normal", "no_data", None, None),
                                         (15.0, "no_data", "normal", 0.2, 0.8)]


def test_tick_without_samples_times_out() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    assert m.update(0.0, 0.9) is not None   # no_data -> warning (0.9 >= 0.8)
    assert m.tick(4.9) is None
    event = m.tick(5.0)
    assert (event.from_state, event.to_state, event.at) == ("warning", "no_data", 5.0)
    assert m.tick(60.0) is None             # already no_data


def test_restored_state_times_out_from_the_first_update() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS, state="alarm")
    assert m.update(100.0, None, measured=False) is None
    assert m.update(105.0, None, measured=False).to_state == "no_data"


def test_hold_zero_is_immediate() -> None:
    m = AlarmMachine("B1", HEAVE, AlarmSettings(hold_s=0.0, clear_hold_s=0.0), state="normal")
    assert m.update(0.0, 1.0).to_state == "alarm"
    assert m.update(1.0, 0.95) is None            # hysteresis: 0.95 >= 0.9
    assert m.update(2.0, 0.89).to_state == "warning"


def test_nan_value_is_no_value() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    assert m.update(0.0, math.nan) is None and m.state == "no_data"


def test_time_must_not_go_back() -> None:
    m = AlarmMachine("B1", HEAVE, SETTINGS)
    m.update(10.0, 0.0)
    with pytest.raises(CriteriaError, match="not decrease"):
        m.update(9.0, 0.0)


def test_acknowledgement() -> None:
    m = AlarmMachine("B1", HEAVE, AlarmSettings(hold_s=0.0))
    m.update(0.0, 0.1)
    with pytest.raises(CriteriaError, match="is normal"):
        m.acknowledge("ana", "seen", 0.5)
    m.update(1.0, 1.2)
    with pytest.raises(CriteriaError, match="who .* and a note"):
        m.acknowledge("ana", "  ", 2.0)
    with pytest.raises(CriteriaError, match="before the transition"):
        m.acknowledge("ana", "seen", 0.5)
    ack = m.acknowledge(" ana ", "crane 2 stopped", 3.0)
    assert (ack.berth, ack.dof, ack.state, ack.by, ack.note, ack.at, ack.transition_at) == \
        ("B1", "heave", "alarm", "ana", "crane 2 stopped", 3.0, 1.0)
    assert m.acknowledgement is ack
    with pytest.raises(CriteriaError, match="already acknowledged by ana at 3.0"):
        m.acknowledge("bo", "again", 4.0)
    m.tick(100.0)  # -> no_data: a new state to acknowledge
    assert m.acknowledgement is None
    assert m.acknowledge("bo", "camera fogged", 101.0).state == "no_data"


@pytest.mark.parametrize(("name", "value"), [
    ("warning_fraction", 1.0), ("warning_fraction", 0.0), ("hold_s", -1.0),
    ("hysteresis", 1.0), ("no_data_timeout_s", 0.0), ("window_s", math.inf),
    ("min_coverage", 1.5)])
def test_bad_settings(name: str, value: float) -> None:
    with pytest.raises(CriteriaError, match=name):
        AlarmSettings(**{name: value})
    with pytest.raises(CriteriaError, match="unknown alarm settings hold"):
        AlarmSettings().replace(hold=3)


def test_bad_initial_state() -> None:
    with pytest.raises(CriteriaError, match="alarm state must be one of"):
        AlarmMachine("B1", HEAVE, state="ok")
