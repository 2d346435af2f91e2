"""Sliding windows: edges, warm-up, gaps (no value rather than zero), declared sample period."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vesselmotion.criteria import CriteriaError, SlidingWindow, windowed_statistic


def test_empty_series() -> None:
    out = windowed_statistic(np.array([]), np.array([]), 10.0, "peak_to_peak")
    assert out.shape == (0,)


def test_warm_up_then_the_window_slides_past_a_spike() -> None:
    # dt 1 s, window 10 s, 80 % coverage: a value needs 8 samples -> first at t = 7.
    # A spike of 0.5 at t = 12 is inside (t - 10, t] for t = 12 .. 21.
    t = np.arange(30.0)
    x = np.zeros(30)
    x[12] = 0.5
    out = windowed_statistic(t, x, 10.0, "peak_to_peak")
    assert np.isnan(out[:7]).all()
    expected = np.where((t >= 12) & (t <= 21), 0.5, 0.0)
    np.testing.assert_array_equal(out[7:], expected[7:])


def test_edges_survive_float_noise_of_converted_times() -> None:
    # Times k * 0.1 * 10 are not exactly k; the spike must still leave at t = 22.
    t = np.arange(40) * 0.1 * 10.0
    x = np.zeros(40)
    x[12] = 1.0
    out = windowed_statistic(t, x, 10.0, "peak_to_peak")
    assert out[21] == 1.0 and out[22] == 0.0


def test_a_gap_gives_no_value_not_zero() -> None:
    # NaN at t = 20 .. 24: the window (t-10, t] holds 10 samples, of which finite:
    # t = 20: 9, 21: 8, 22: 7 (<8: no value) ... 31: 7, 32: 8 (value again).
    t = np.arange(40.0)
    x = np.sin(t)
    x[20:25] = np.nan
    out = windowed_statistic(t, x, 10.0, "zero_to_peak")
    assert np.isfinite(out[20]) and np.isfinite(out[21])
    assert np.isnan(out[22:32]).all()
    assert np.isfinite(out[32:]).all()
    assert (out[np.isfinite(out)] > 0.5).all()  # never a zero standing for missing data


def test_sine_in_a_full_window() -> None:
    fs = 8.0
    t = np.arange(int(600 * fs)) / fs
    x = 0.25 * np.sin(2 * np.pi * t / 8.0)  # 64 samples a period: crests are sampled
    last = {name: windowed_statistic(t, x, 120.0, name)[-1]
            for name in ("peak_to_peak", "zero_to_peak", "significant_amplitude")}
    assert last["peak_to_peak"] == pytest.approx(0.5, abs=1e-3)
    assert last["zero_to_peak"] == pytest.approx(0.25, abs=1e-3)
    assert last["significant_amplitude"] == pytest.approx(math.sqrt(2) * 0.25, abs=1e-3)


def test_declared_period_counts_frames_that_never_arrived() -> None:
    # Only every other 1-s frame arrives: estimated spacing 2 s says "full", the declared
    # 1-s period says "half covered" -> no value.
    t = np.arange(0.0, 40.0, 2.0)
    estimated, declared = SlidingWindow(10.0), SlidingWindow(10.0, sample_period_s=1.0)
    for ti in t:
        estimated.push(ti, 1.0)
        declared.push(ti, 1.0)
    assert estimated.coverage() == pytest.approx(1.0)
    assert estimated.statistic("peak_to_peak") == 0.0
    assert declared.coverage() == pytest.approx(0.5)
    assert declared.statistic("peak_to_peak") is None


def test_channels_are_independent() -> None:
    window = SlidingWindow(4.0, n_channels=2)
    for k in range(6):
        window.push(float(k), [float(k), np.nan if k > 2 else 1.0])
    assert window.statistic("peak_to_peak", 0) == 3.0       # samples 2..5
    assert window.statistic("peak_to_peak", 1) is None      # one finite sample of four
    assert len(window) == 4


def test_buffer_growth_and_compaction_keep_the_window() -> None:
    window = SlidingWindow(100.0)
    for k in range(1000):
        window.push(float(k), float(k % 7))
    assert len(window) == 100 and window.t_now == 999.0
    assert window.statistic("peak_to_peak") == 6.0


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"window_s": 0}, "window_s"), ({"window_s": math.nan}, "window_s"),
    ({"window_s": 10, "min_coverage": 0}, "min_coverage"),
    ({"window_s": 10, "sample_period_s": -1}, "sample_period_s"),
])
def test_bad_window_settings(kwargs: dict, message: str) -> None:
    with pytest.raises(CriteriaError, match=message):
        SlidingWindow(**kwargs)


def test_samples_must_come_in_time_order() -> None:
    window = SlidingWindow(10.0, n_channels=2)
    window.push(5.0, [0, 0])
    with pytest.raises(CriteriaError, match="increasing"):
        window.push(5.0, [0, 0])
    with pytest.raises(CriteriaError, match="needs 2 values"):
        window.push(6.0, [0, 0, 0])
    with pytest.raises(ValueError, match="unknown statistic"):
        window.statistic("mean")
