"""Froude scaling: hand-worked 1:100 and 1:25 figures."""

import math

import numpy as np
import pytest

from vesselmotion.motion.froude import length_factor, time_factor, to_prototype, velocity_factor
from vesselmotion.motion.series import MotionSeries


def _series(t, motions, status=None, meta=None):
    n = len(t)
    return MotionSeries(t_s=t, frame=np.arange(n), motions=motions, rms_px=np.full(n, 0.1),
                        n_points=np.full(n, 8), status=status or ("ok",) * n, meta=meta or {"scale": "model"})


def test_factors_hand_worked():
    assert length_factor(100) == 100
    assert time_factor(100) == pytest.approx(10.0)
    assert velocity_factor(25) == pytest.approx(5.0)
    # A 1:100 model moving 0.5 m/s stands for a ship moving 5 m/s (~9.7 knots).
    assert 0.5 * velocity_factor(100) == pytest.approx(5.0)


@pytest.mark.parametrize("bad", [0, -1, math.nan, math.inf])
def test_bad_scale(bad):
    with pytest.raises(ValueError, match="scale"):
        length_factor(bad)


def test_model_to_prototype_1_100():
    m = np.array([[0.0] * 6, [0.010, -0.002, 0.005, 3.0, -1.5, 0.25], [np.nan] * 6])
    s = _series(np.array([0.0, 60.0, 61.0]), m, status=("ok", "ok", "lost"))
    p = to_prototype(s, 100)
    np.testing.assert_allclose(p.t_s, [0.0, 600.0, 610.0])
    np.testing.assert_allclose(p.motions[1], [1.0, -0.2, 0.5, 3.0, -1.5, 0.25])   # 10 mm -> 1 m
    assert np.isnan(p.motions[2]).all()
    assert p.meta["scale"] == "prototype (1:100 Froude)"
    assert p.status == s.status and np.array_equal(p.frame, s.frame)
    assert s.meta["scale"] == "model" and s.motions[1, 0] == 0.010   # input untouched


def test_time_origin_and_non_integer_scale():
    s = _series(np.array([1000.0, 1002.0]), np.zeros((2, 6)))
    p = to_prototype(s, 30.25, t_origin_s=1000.0)
    np.testing.assert_allclose(p.t_s, [1000.0, 1011.0])   # 2 s x sqrt(30.25) = 11 s
    assert p.meta["scale"] == "prototype (1:30.25 Froude)"


def test_refuses_double_scaling_and_empty_series():
    s = _series(np.array([0.0]), np.zeros((1, 6)))
    with pytest.raises(ValueError, match="already"):
        to_prototype(to_prototype(s, 100), 100)
    empty = to_prototype(_series(np.empty(0), np.empty((0, 6))), 50)
    assert len(empty) == 0 and empty.meta["scale"] == "prototype (1:50 Froude)"
