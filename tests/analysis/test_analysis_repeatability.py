"""Repeatability: identical runs give 0, runs with independent noise sigma give sqrt(2)·sigma."""

from __future__ import annotations

import math

import numpy as np
import pytest
from analysis_support import broadband, motions_of

from vesselmotion.analysis.errors import AnalysisError
from vesselmotion.analysis.repeatability import aligned_on_first, repeatability

T = np.arange(0, 240, 0.04)


def _run(start_s: float = 0.0, sigma_m: float = 0.0, sigma_deg: float = 0.0, seed: int = 0):
    """The same motion, recorded from ``start_s`` on its clock (t = 0 at the run's start), plus noise."""
    rng = np.random.default_rng(seed)
    heave = 0.02 * broadband(T + start_s) + sigma_m * rng.standard_normal(T.size)
    roll = 1.5 * broadband(T + start_s, 1) + sigma_deg * rng.standard_normal(T.size)
    return motions_of(T, {"heave": heave, "roll": roll})


def test_identical_runs_have_zero_resolution() -> None:
    result = repeatability([_run(), _run(), _run()])
    assert len(result.pairs) == 3
    for dof in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        assert result.resolution[dof] < 1e-9
    for p in result.pairs:
        assert abs(p.clock.lag_s) < 1e-9


def test_independent_noise_gives_sqrt2_sigma() -> None:
    # Four runs started whole frames apart, each with its own noise.
    sigma_m, sigma_deg = 0.5e-3, 0.02
    runs = [_run(s, sigma_m, sigma_deg, seed=k) for k, s in enumerate((0.0, 1.04, 2.52, 0.36))]
    result = repeatability(runs, dofs=("heave", "roll"))
    assert len(result.pairs) == 6
    # The RMSE of the difference of two independent noises is sqrt(2) sigma.
    assert result.resolution["heave"] == pytest.approx(math.sqrt(2) * sigma_m, rel=0.03)
    assert result.resolution["roll"] == pytest.approx(math.sqrt(2) * sigma_deg, rel=0.03)
    assert result.noise_per_run["heave"] == pytest.approx(sigma_m, rel=0.03)
    # The lags are the start differences: run j's t = 0 is at run i's t = start_j - start_i.
    lag_01 = next(p for p in result.pairs if (p.i, p.j) == (0, 1)).clock.lag_s
    assert lag_01 == pytest.approx(1.04, abs=0.002)
    times = aligned_on_first(runs, result)
    assert times[1][0] == pytest.approx(1.04, abs=0.002)
    assert set(result.to_dict()) == {"resolution", "spread", "noise_per_run", "pairs"}


def test_a_fractional_frame_lag_interpolates_the_noise_down() -> None:
    # Lag 25.325 frames: run 2 is interpolated at d = 0.325 between its samples, so its
    # noise becomes sigma sqrt((1 - d)² + d²) and the RMSE sigma sqrt(1 + (1 - d)² + d²).
    sigma_m, d = 0.5e-3, 0.325
    result = repeatability([_run(0.0, sigma_m, 0.01, 0), _run(25.325 * 0.04, sigma_m, 0.01, 1)], dofs=("heave",))
    expected = sigma_m * math.sqrt(1 + (1 - d) ** 2 + d**2)
    assert result.resolution["heave"] == pytest.approx(expected, rel=0.03)


def test_one_run_is_not_enough() -> None:
    with pytest.raises(AnalysisError, match="at least 2 runs"):
        repeatability([_run()])
