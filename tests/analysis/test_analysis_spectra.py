"""Spectra, bands and zero-crossing statistics against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vesselmotion.analysis.errors import AnalysisError
from vesselmotion.analysis.spectra import (band_energy, band_limits_hz, band_statistics, default_segment_s,
                                           welch_cross_spectrum, welch_spectrum)
from vesselmotion.analysis.statistics import rms, significant_amplitude, significant_amplitude_from_m0
from vesselmotion.analysis.summary import summarise_dof
from vesselmotion.analysis.zero_crossing import zero_crossing_statistics, zero_up_crossing_waves

A_M = 0.37
PERIOD_S = 12.0
FS_HZ = 4.0  # 48 samples a period: the crests and troughs are sampled exactly


def _sine(n_periods: int = 100, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(n_periods * PERIOD_S * FS_HZ)) / FS_HZ
    return t, offset + A_M * np.sin(2 * np.pi * t / PERIOD_S + 0.3)


@pytest.mark.parametrize("offset", [0.0, 3.0])
def test_sine_significant_amplitude_both_ways(offset: float) -> None:
    t, x = _sine(offset=offset)
    spec = welch_spectrum(t, x)
    # m0 = A²/2 for a sine, so the spectral significant amplitude is sqrt(2)·A ...
    assert band_energy(spec) == pytest.approx(A_M**2 / 2, rel=5e-3)
    assert significant_amplitude_from_m0(band_energy(spec)) == pytest.approx(math.sqrt(2) * A_M, rel=3e-3)
    assert significant_amplitude(x) == pytest.approx(math.sqrt(2) * A_M, rel=1e-3)
    # ... while every zero-up-crossing wave is 2A high: H1/3 = 2A and H1/3 / 2 = A.
    zc = zero_crossing_statistics(t, x)
    assert zc.n_waves in (98, 99)
    assert zc.h_third == pytest.approx(2 * A_M, rel=1e-3)
    assert zc.significant_amplitude == pytest.approx(A_M, rel=1e-3)
    assert zc.t_z_s == pytest.approx(PERIOD_S, rel=1e-6)
    assert rms(x) == pytest.approx(A_M / math.sqrt(2), rel=1e-3)


def test_the_two_agree_for_a_narrow_band_gaussian_record() -> None:
    # Rayleigh-distributed heights: H1/3 = 4.004 sqrt(m0) (Longuet-Higgins 1952), so
    # H1/3 / 2 = 2 sqrt(m0) within ~1 % for a narrow spectrum (here 4 % wide at 0.1 Hz).
    rng = np.random.default_rng(5)
    dt, n = 0.5, 2**16
    f = np.fft.rfftfreq(n, dt)
    c = (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) * np.exp(-0.25 * ((f - 0.1) / 0.004) ** 2)
    x = np.fft.irfft(c, n)
    t = np.arange(n) * dt
    zc = zero_crossing_statistics(t, x)
    assert zc.n_waves > 3000
    spectral = significant_amplitude_from_m0(band_energy(welch_spectrum(t, x)))
    assert zc.significant_amplitude == pytest.approx(spectral, rel=0.03)
    assert zc.t_z_s == pytest.approx(10.0, rel=0.02)


def test_white_noise_spectrum_integrates_to_its_variance() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(20000) * 0.04
    x = 0.02 * rng.standard_normal(t.size)
    spec = welch_spectrum(t, x, segment_s=40.0)
    assert spec.segment_samples == 1000 and spec.df_hz == pytest.approx(0.025)
    assert band_energy(spec) == pytest.approx(np.var(x), rel=0.02)
    # Flat density: variance / Nyquist band width.
    assert np.median(spec.psd[1:-1]) == pytest.approx(0.02**2 / 12.5, rel=0.1)


def test_bands_are_placed_by_froude_at_model_scale() -> None:
    lw = band_limits_hz(100.0)["long_wave"]
    # 30-300 s prototype / sqrt(100) = 3-30 s at 1:100.
    assert lw == pytest.approx((1 / 30.0, 1 / 3.0))
    assert band_limits_hz(1.0)["wind_wave"] == (pytest.approx(1 / 30.0), math.inf)
    assert default_segment_s(100.0) == pytest.approx(60.0)
    t = np.arange(0, 1800, 0.05)
    slow, fast = 0.2 * np.sin(2 * np.pi * t / 10.0), 0.05 * np.sin(2 * np.pi * t / 1.0)
    stats = {b.name: b for b in band_statistics(welch_spectrum(t, slow + fast, scale=100.0), 100.0)}
    # 10 s model = 100 s prototype: long wave; 1 s model = 10 s prototype: wind wave.
    assert stats["long_wave"].m0 == pytest.approx(0.2**2 / 2, rel=0.02)
    assert stats["wind_wave"].m0 == pytest.approx(0.05**2 / 2, rel=0.02)
    assert stats["very_low"].m0 < 1e-4 * stats["long_wave"].m0
    assert stats["long_wave"].peak_period_s == pytest.approx(10.0, rel=0.05)
    assert stats["wind_wave"].significant_amplitude == pytest.approx(2 * math.sqrt(0.05**2 / 2), rel=0.02)


def test_short_gaps_are_bridged_and_long_ones_split_the_record() -> None:
    t, x = _sine(200)
    gappy = x.copy()
    gappy[1000:1002] = np.nan        # two lost frames: bridged
    gappy[5000:5100] = np.nan        # 25 s lost: the record is split there
    spec = welch_spectrum(t, gappy, segment_s=120.0)
    assert band_energy(spec) == pytest.approx(A_M**2 / 2, rel=5e-3)
    with pytest.raises(AnalysisError, match="at least 8"):
        # Only every fourth sample measured: every gap is too long to bridge, no run is 8 long.
        welch_spectrum(t[:40], np.where(np.arange(40) % 4 == 0, x[:40], np.nan))


def test_cross_spectrum_of_a_delayed_scaled_copy() -> None:
    t = np.arange(0, 600, 0.1)
    x = np.sin(2 * np.pi * 0.2 * t)
    y = 1.5 * np.sin(2 * np.pi * 0.2 * (t - 0.5))  # y lags x by 0.5 s: phase -36 deg at 0.2 Hz
    cs = welch_cross_spectrum(t, x, y, segment_s=100.0)
    k = int(np.argmax(cs.pxx))
    assert cs.f_hz[k] == pytest.approx(0.2)
    assert abs(cs.pxy[k]) / cs.pxx[k] == pytest.approx(1.5, rel=1e-6)
    assert math.degrees(np.angle(cs.pxy[k])) == pytest.approx(-36.0, abs=0.01)


def test_a_wave_with_a_gap_is_not_counted() -> None:
    t = np.arange(0, 120, 0.25)
    # Up-crossings at t = 12 k + 0.955 s, k = 0..9: 9 complete waves between them.
    x = np.sin(2 * np.pi * t / 12.0 - 0.5)
    heights, periods = zero_up_crossing_waves(t, x)
    assert heights.size == 9
    gappy = x.copy()
    gappy[120] = np.nan  # t = 30 s: inside the third wave (24.955 to 36.955 s)
    assert zero_up_crossing_waves(t, gappy)[0].size == 8
    # A gap on a crossing (t = 25 s, between samples 99 and 100) loses that crossing, so the
    # waves on both sides of it merge into one that holds the gap: two fewer.
    gappy = x.copy()
    gappy[100] = np.nan
    assert zero_up_crossing_waves(t, gappy)[0].size == 7
    empty = zero_crossing_statistics(t[:10], x[:10])
    assert empty.n_waves == 0 and math.isnan(empty.h_third)


def test_summary_collects_every_definition() -> None:
    t, x = _sine(100)
    s = summarise_dof(t, x, "heave")
    assert s.unit == "m" and s.n == t.size
    assert s.max == pytest.approx(A_M, rel=1e-3) and s.peak_to_peak == pytest.approx(2 * A_M, rel=1e-3)
    assert s.spectral_significant_amplitude == pytest.approx(math.sqrt(2) * A_M, rel=3e-3)
    assert s.zero_crossing.significant_amplitude == pytest.approx(A_M, rel=1e-3)
    assert [b.name for b in s.bands] == ["very_low", "long_wave", "wind_wave"]
    body = s.to_dict()
    assert body["zero_crossing"]["h_third"] == pytest.approx(2 * A_M, rel=1e-3)
