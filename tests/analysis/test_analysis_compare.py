"""Alignment and comparison with a reference: known lags, drifts, gains and offsets are recovered."""

from __future__ import annotations

import math

import numpy as np
import pytest
from analysis_support import broadband, motions_of, reference_of

from vesselmotion.analysis.align import AlignOptions, ClockFit, estimate_lag, fit_clock
from vesselmotion.analysis.compare import CompareOptions, compare, error_metrics, measured_scale
from vesselmotion.analysis.errors import AnalysisError

DT_S = 0.04  # 25 frames/s camera
T_M = np.arange(0, 300, DT_S)


def _pair(lag_s: float, drift: float = 0.0, gain: float = 1.0, ref_dt_s: float = 0.01):
    """Measured = broadband(t); reference sampled on its own clock: ref(tau) = m(tau + lag + drift (tau - 5)) / gain."""
    tau = np.arange(5.0, 290.0, ref_dt_s)
    on_meas = tau + lag_s + drift * (tau - tau[0])
    measured = motions_of(T_M, {"heave": 0.01 * broadband(T_M), "roll": 2.0 * broadband(T_M, seed=1)})
    reference = reference_of(tau, {"heave": 0.01 * broadband(on_meas) / gain, "roll": 2.0 * broadband(on_meas, 1) / gain})
    return measured, reference


@pytest.mark.parametrize("lag_s", [0.0, 0.3137, -1.2345, 7.77])
def test_a_known_lag_and_gain_are_recovered(lag_s: float) -> None:
    measured, reference = _pair(lag_s, gain=1.07)
    cmp = compare(measured, reference, CompareOptions(align=AlignOptions(estimate_drift=False)))
    assert abs(cmp.clock.lag_s - lag_s) < 0.05 * DT_S  # a twentieth of a camera frame
    for dof in ("heave", "roll"):
        m = cmp.dofs[dof]
        # measured = 1.07 x reference exactly, so the regression slope is 1.07 (within 1 %) ...
        assert m.gain == pytest.approx(1.07, rel=0.01)
        assert m.correlation > 0.999
        # ... and so is |H| in every band that holds motion (coherence ~1).
        for band in m.bands:
            if band.reference_m0 > 1e-3 * (m.rmse ** 2 + band.reference_m0):
                assert band.gain == pytest.approx(1.07, rel=0.01), band
                assert band.coherence > 0.99


def test_lag_estimate_is_a_fraction_of_a_sample() -> None:
    # Grid lag of 7.3 camera frames; the parabola and the spline refinement take it below 0.02 frame.
    lag = 7.3 * DT_S
    measured, reference = _pair(lag)
    cols = [2, 3]
    found, rho = estimate_lag(measured.t_s, measured.motions[:, cols], reference.t_s, reference.motions[:, cols])
    assert abs(found - lag) < 0.02 * DT_S
    assert rho > 0.9999


def test_a_clock_drift_is_recovered() -> None:
    measured, reference = _pair(0.25, drift=200e-6)
    clock = compare(measured, reference).clock
    assert clock.drift_ppm == pytest.approx(200.0, abs=3.0)
    assert clock.lag_s == pytest.approx(0.25, abs=0.2 * DT_S)
    assert clock.n_windows >= 6
    # Mapping round trip.
    tau = np.array([5.0, 100.0, 289.0])
    assert clock.reference_time(clock.measured_time(tau)) == pytest.approx(tau)
    # 200 ppm over 285 s = 57 ms: without the drift the end would be more than a frame off.
    no_drift = compare(measured, reference, CompareOptions(align=AlignOptions(estimate_drift=False)))
    assert compare(measured, reference).dofs["roll"].rmse < 0.2 * no_drift.dofs["roll"].rmse


def test_given_lag_and_drift_are_used_as_they_are() -> None:
    measured, reference = _pair(0.5, drift=100e-6)
    fixed = fit_clock(measured.t_s, measured.motions[:, [2]], reference.t_s, reference.motions[:, [2]],
                      AlignOptions(lag_s=0.5, drift=100e-6))
    assert fixed == ClockFit(0.5, 100e-6, 5.0)
    # Drift given, lag estimated: the lag at the reference's start.
    lag_only = fit_clock(measured.t_s, measured.motions[:, [2]], reference.t_s, reference.motions[:, [2]],
                         AlignOptions(drift=100e-6))
    assert lag_only.lag_s == pytest.approx(0.5, abs=0.05 * DT_S)


def test_error_metrics_by_hand() -> None:
    x = np.array([0.0, 1.0, 2.0, 3.0])
    y = 2.0 * x + 0.5            # gain 2, offset 0.5; errors 0.5, 1.5, 2.5, 3.5
    m = error_metrics(x, y, "heave")
    assert m.bias == pytest.approx(2.0)
    assert m.rmse == pytest.approx(math.sqrt((0.25 + 2.25 + 6.25 + 12.25) / 4))
    assert m.error_std == pytest.approx(math.sqrt(1.25))
    assert (m.gain, m.offset, m.correlation) == pytest.approx((2.0, 0.5, 1.0))
    # Angles: 359 against 1 deg is an error of -2 deg, not 358.
    assert error_metrics(np.array([1.0, 1.0, 1.0]), np.array([359.0, 359.0, 359.0]), "yaw").bias == pytest.approx(-2.0)


def test_per_band_gains_differ_when_the_system_does() -> None:
    # A measuring system that reads long waves at 0.9 and wind waves at 1.1 of the reference.
    t = np.arange(0, 1200, 0.04)
    slow = lambda s: 0.2 * np.sin(2 * np.pi * s / 100.0) + 0.1 * np.sin(2 * np.pi * s / 61.0)  # noqa: E731
    fast = lambda s: 0.05 * broadband(s)  # noqa: E731  (periods 1.1-20 s)
    measured = motions_of(t, {"sway": 0.9 * slow(t) + 1.1 * fast(t)})
    reference = reference_of(t, {"sway": slow(t) + fast(t)})
    cmp = compare(measured, reference, CompareOptions(align=AlignOptions(lag_s=0.0), segment_s=600.0))
    bands = {b.name: b for b in cmp.dofs["sway"].bands}
    assert bands["long_wave"].gain == pytest.approx(0.9, rel=0.01)
    assert bands["wind_wave"].gain == pytest.approx(1.1, rel=0.01)
    assert 0.9 < cmp.dofs["sway"].gain < 1.1  # the regression mixes both


def test_reference_at_prototype_scale_is_brought_to_model_scale() -> None:
    # Motions of a 1:100 model; the reference gives prototype values (x 100, times x 10).
    t = np.arange(0, 120, 0.04)
    measured = motions_of(t, {"heave": 0.01 * broadband(t * 3)})
    tau = np.arange(0, 1150, 0.2)  # prototype seconds
    reference = reference_of(tau, {"heave": 100 * 0.01 * broadband(tau / 10 * 3)}, scale="prototype")
    cmp = compare(measured, reference, CompareOptions(scale=100.0))
    assert abs(cmp.clock.lag_s) < 0.05 * 0.04
    assert cmp.dofs["heave"].gain == pytest.approx(1.0, rel=0.01)
    assert cmp.band_scale == 100.0
    with pytest.raises(AnalysisError, match="model scale N"):
        compare(measured, reference)


def test_nothing_in_common_is_an_error() -> None:
    t = np.arange(0, 60, 0.04)
    with pytest.raises(AnalysisError, match="cannot compare"):
        compare(motions_of(t, {"heave": broadband(t)}), reference_of(t, {"heave": broadband(t)}),
                CompareOptions(dofs=("pitch",)))
    with pytest.raises(AnalysisError, match="do not overlap"):
        compare(motions_of(t, {"heave": broadband(t)}), reference_of(t + 1000, {"heave": broadband(t)}),
                CompareOptions(align=AlignOptions(max_lag_s=5.0)))


def test_scale_label_of_a_motions_file() -> None:
    assert measured_scale({"scale": "prototype (1:100 Froude)"}) == ("prototype", 100.0)
    assert measured_scale({}) == ("model", None)


def test_lost_frames_are_left_out_not_invented() -> None:
    measured, reference = _pair(0.2)
    status = list(measured.status)
    status[1000:1100] = ["lost"] * 100
    gappy = motions_of(measured.t_s, {"heave": measured.dof("heave"), "roll": measured.dof("roll")}, status)
    fixed = CompareOptions(align=AlignOptions(lag_s=0.2))
    assert compare(measured, reference, fixed).dofs["heave"].n - compare(gappy, reference, fixed).dofs["heave"].n == 100
    cmp = compare(gappy, reference)
    assert cmp.clock.lag_s == pytest.approx(0.2, abs=0.05 * DT_S)
    assert cmp.dofs["heave"].gain == pytest.approx(1.0, rel=1e-3)


def test_an_insignificant_drift_is_taken_as_zero() -> None:
    # No drift, but noisy measurements on a short record: the windows' lags scatter without
    # a trend beyond 3 standard errors, so no drift is reported.
    t = np.arange(0, 20, DT_S)
    rng = np.random.default_rng(4)
    measured = motions_of(t, {"heave": 0.01 * broadband(t) + 4e-4 * rng.standard_normal(t.size)})
    tau = np.arange(0.5, 19.5, 0.01)
    reference = reference_of(tau, {"heave": 0.01 * broadband(tau + 0.1)})
    clock = compare(measured, reference).clock
    assert clock.drift == 0.0 and clock.n_windows == 0
    assert clock.lag_s == pytest.approx(0.1, abs=0.1 * DT_S)
