"""RTS smoother: its measured frequency response against the documented Wiener formula."""

import numpy as np
import pytest

from vesselmotion.motion.series import MotionSeries
from vesselmotion.motion.smoothing import SmootherConfig, gain_at, rts_smooth, smooth_series

FS = 25.0


def _gain(f_hz, cutoff_hz, n=2500):
    t = np.arange(n) / FS
    y = np.sin(2 * np.pi * f_hz * t)
    s = rts_smooth(t, y, cutoff_hz)
    core = slice(200, n - 200)  # away from the ends
    # Amplitude by projection on the input sine (zero-phase smoother: no quadrature part).
    return 2 * np.mean(s[core] * y[core]) / (2 * np.mean(y[core] ** 2)) * 1.0


@pytest.mark.parametrize("ratio", [0.2, 0.5, 1.0, 1.5])
def test_frequency_response_follows_the_formula(ratio):
    fc = 4.0
    measured = _gain(ratio * fc, fc)
    assert measured == pytest.approx(float(gain_at(ratio * fc, fc)), abs=0.04)


def test_wave_band_kept_within_one_percent_and_noise_reduced():
    rng = np.random.default_rng(0)
    t = np.arange(5000) / FS
    wave = 0.01 * np.sin(2 * np.pi * 1.2 * t)  # 1.2 Hz model scale (12 s prototype at 1:100)
    noise = rng.normal(0, 0.0005, t.size)
    s = rts_smooth(t, wave + noise, SmootherConfig().cutoff_hz)
    core = slice(100, -100)
    # White noise keeps the power of the smoother's equivalent noise bandwidth:
    # integral of H^2 = f_c * 3 pi / (8 sqrt 2) out of the Nyquist band FS / 2.
    fc = SmootherConfig().cutoff_hz
    expected = 0.0005 * np.sqrt(fc * 3 * np.pi / (8 * np.sqrt(2)) / (FS / 2))
    assert np.sqrt(np.mean((s[core] - wave[core]) ** 2)) == pytest.approx(expected, rel=0.1)
    assert 0.99 < _gain(1.2, SmootherConfig().cutoff_hz) < 1.01


def test_gaps_stay_gaps_and_empty_series():
    t = np.arange(100) / FS
    y = np.sin(t)
    y[40:50] = np.nan
    s = rts_smooth(t, y, 5.0)
    assert np.isnan(s[40:50]).all() and np.isfinite(s[:40]).all() and np.isfinite(s[50:]).all()
    empty = MotionSeries(np.empty(0), np.empty(0, int), np.empty((0, 6)), np.empty(0), np.empty(0, int), ())
    assert len(smooth_series(empty)) == 0
    with pytest.raises(ValueError, match="cutoff_hz"):
        SmootherConfig(cutoff_hz=0)


def test_smooth_series_keeps_raw_untouched():
    t = np.arange(50) / FS
    m = np.column_stack([np.sin(t + k) for k in range(6)])
    raw = MotionSeries(t, np.arange(50), m, np.zeros(50), np.full(50, 14), ("ok",) * 50)
    sm = smooth_series(raw)
    assert np.array_equal(raw.motions, m) and "RTS" in sm.meta["smoothing"]
    assert not np.array_equal(sm.motions, m)
