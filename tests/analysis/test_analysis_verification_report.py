"""Static verification report: % errors, prototype values and the 0.1 m criterion by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from analysis_support import motions_of

from vesselmotion.analysis.errors import AnalysisError
from vesselmotion.analysis.figures import verification_figures
from vesselmotion.analysis.verification_report import (StaticMeasurement, measurements_from_bench,
                                                       static_displacement, verification_rows, verification_summary)


def _m(known: dict, measured: list[float], label: str = "pose") -> StaticMeasurement:
    return StaticMeasurement(label, known, np.array(measured))


def test_percent_error_prototype_error_and_criterion() -> None:
    # 1:100 model. Surge 10 mm measured 10.98 mm: error 0.98 mm = 9.8 % (the study's Table 1
    # figure); at prototype 1.0 m moved, 0.098 m wrong: within the 0.1 m criterion.
    # Heave 150 mm measured 151.5 mm: 1 %, 0.15 m at prototype: outside.
    rows = verification_rows([
        _m({"surge": 0.010}, [0.01098, 0.0002, -0.0001, 0.01, -0.03, 0.0]),
        _m({"heave": 0.150}, [0.0, 0.0, 0.1515, 0.0, 0.0, 0.0]),
        _m({"roll": -15.0}, [0.0, 0.0, 0.0, -15.0105, 0.0, 0.0]),
    ], scale=100.0)
    surge, heave, roll = rows  # sorted by DOF
    assert surge.error == pytest.approx(0.00098) and surge.error_percent == pytest.approx(9.8)
    assert surge.known_prototype == pytest.approx(1.0) and surge.error_prototype == pytest.approx(0.098)
    assert surge.meets_criterion is True
    # Cross-talk: the largest other translation (0.2 mm) and rotation (0.03 deg).
    assert (surge.crosstalk_m, surge.crosstalk_deg) == pytest.approx((0.0002, 0.03))
    assert heave.error_percent == pytest.approx(1.0) and heave.error_prototype == pytest.approx(0.15)
    assert heave.meets_criterion is False
    assert roll.error == pytest.approx(-0.0105) and roll.error_percent == pytest.approx(0.07)
    assert roll.meets_criterion is None and roll.known_prototype == -15.0
    summary = verification_summary(rows)
    assert summary["surge"]["criterion_met"] == 1 and summary["heave"]["criterion_met"] == 0
    assert summary["roll"]["max_error_percent"] == pytest.approx(0.07)


def test_known_values_must_be_non_zero() -> None:
    with pytest.raises(ValueError, match="non-zero"):
        _m({"sway": 0.0}, [0] * 6)


def test_static_displacement_is_the_median_of_the_window() -> None:
    t = np.arange(0, 20, 0.5)
    heave = np.where(t < 10, 0.0, 0.05)
    heave[25] = 0.9  # one wild frame in the displaced window: the median ignores it
    status = ["ok"] * t.size
    status[26] = "lost"
    series = motions_of(t, {"heave": heave}, status)
    value, spread, n = static_displacement(series, 12.0, 19.5)
    assert value[2] == pytest.approx(0.05) and n == 15
    assert spread[2] > 0
    with pytest.raises(AnalysisError, match="no measured frame"):
        static_displacement(series, 30.0, 40.0)


def test_the_bench_verification_results_feed_the_report() -> None:
    from vesselmotion.bench.verification import CaseResult, StaticCase

    results = [CaseResult(StaticCase("surge", -0.010, 9.80), "ok", np.array([-0.0102, 0, 0, 0, 0, 0.001])),
               CaseResult(StaticCase("yaw", 45.0, 0.38), "lost", None, reason="tracker")]
    rows = verification_rows(measurements_from_bench(results))
    surge, yaw = rows
    assert surge.error_percent == pytest.approx(2.0) and surge.study_percent == 9.80
    assert math.isnan(yaw.error) and yaw.study_percent == 0.38
    assert verification_summary(rows)["yaw"]["failed"] == 1
    figs = verification_figures(rows)
    # Translations: |error| and % plots (the failed rotation leaves no rotation plot).
    assert len(figs) == 2
    assert figs[0]["layout"]["shapes"][0]["y0"] == 0.1
    assert figs[0]["data"][0]["x"] == [pytest.approx(0.010)]
