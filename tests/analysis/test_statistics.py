"""The statistic definitions against hand-derived values for sines, steps and gaps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vesselmotion.analysis.statistics import (STATISTIC_NAMES, peak_to_peak,
                                              significant_amplitude,
                                              significant_amplitude_from_m0,
                                              spectral_moment_m0, statistic, zero_to_peak)

A_M = 0.37        # amplitude of the test sine, m
PERIOD_S = 12.0   # a long-period moored-ship motion
FS_HZ = 4.0       # 48 samples a period: the sampling hits the crests and troughs exactly


def _sine(offset: float = 0.0, n_periods: int = 50) -> np.ndarray:
    t = np.arange(int(n_periods * PERIOD_S * FS_HZ)) / FS_HZ
    return offset + A_M * np.sin(2 * np.pi * t / PERIOD_S)


@pytest.mark.parametrize("offset", [0.0, 2.5, -7.0])
def test_sine_of_known_amplitude(offset: float) -> None:
    x = _sine(offset)
    assert peak_to_peak(x) == pytest.approx(2 * A_M, abs=1e-3)
    assert zero_to_peak(x) == pytest.approx(A_M, abs=1e-3)
    # m0 = mean(A² sin²) = A²/2 over whole periods, so 2·sqrt(m0) = sqrt(2)·A.
    assert spectral_moment_m0(x) == pytest.approx(A_M**2 / 2, abs=1e-3)
    assert significant_amplitude(x) == pytest.approx(math.sqrt(2) * A_M, abs=1e-3)


def test_m0_equals_the_area_under_the_variance_spectrum() -> None:
    # Parseval: the one-sided periodogram of the mean-removed record integrates to m0,
    # which is what a spectrum-based significant amplitude will use.
    rng = np.random.default_rng(7)
    x = _sine() + 0.05 * rng.standard_normal(_sine().shape)
    dev = x - x.mean()
    n = dev.size
    spectrum = np.abs(np.fft.rfft(dev)) ** 2 / n**2
    spectrum[1:-1] *= 2  # one-sided (n even: the Nyquist bin is not doubled)
    assert spectral_moment_m0(x) == pytest.approx(spectrum.sum(), rel=1e-12)
    assert significant_amplitude(x) == pytest.approx(2 * math.sqrt(spectrum.sum()), rel=1e-12)


def test_zero_to_peak_is_measured_from_the_mean_line() -> None:
    # A one-sided excursion: 0 for 3 samples, 4 for 1 -> mean 1, largest deviation 3.
    x = [0.0, 0.0, 0.0, 4.0]
    assert zero_to_peak(x) == pytest.approx(3.0)
    assert peak_to_peak(x) == pytest.approx(4.0)
    # variance: (3·1² + 3²)/4 = 3 -> significant amplitude 2·sqrt(3)
    assert significant_amplitude(x) == pytest.approx(2 * math.sqrt(3.0))


def test_gaps_are_ignored_not_zeroed() -> None:
    x = np.array([np.nan, 1.0, np.nan, 3.0, 2.0])
    assert peak_to_peak(x) == pytest.approx(2.0)      # not 3 - 0
    assert zero_to_peak(x) == pytest.approx(1.0)      # mean 2
    assert spectral_moment_m0(x) == pytest.approx(2.0 / 3.0)


@pytest.mark.parametrize("x", [[], [np.nan], [np.nan, np.inf]], ids=["empty", "all-nan", "nan-inf"])
def test_no_finite_sample_gives_nan(x: list[float]) -> None:
    with np.errstate(all="raise"):
        for name in STATISTIC_NAMES:
            assert math.isnan(statistic(name)(x)), name


def test_single_sample_has_no_motion() -> None:
    for name in STATISTIC_NAMES:
        assert statistic(name)([5.0]) == 0.0


def test_stack_of_windows_along_an_axis() -> None:
    windows = np.array([[0.0, 2.0, np.nan], [np.nan, np.nan, np.nan], [1.0, 1.0, 4.0]])
    np.testing.assert_allclose(peak_to_peak(windows, axis=1), [2.0, np.nan, 3.0])
    np.testing.assert_allclose(zero_to_peak(windows, axis=1), [1.0, np.nan, 2.0])
    np.testing.assert_allclose(peak_to_peak(windows.T, axis=0), [2.0, np.nan, 3.0])
    np.testing.assert_allclose(significant_amplitude_from_m0(np.array([1.0, 0.25])), [2.0, 1.0])


def test_names_and_unknown_statistic() -> None:
    assert STATISTIC_NAMES == ("peak_to_peak", "zero_to_peak", "significant_amplitude")
    with pytest.raises(ValueError, match="use one of peak_to_peak"):
        statistic("rms")
    with pytest.raises(ValueError, match="scalar"):
        peak_to_peak(3.0)
