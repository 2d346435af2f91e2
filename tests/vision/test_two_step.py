"""The two-step model of :mod:`vesselmotion.vision.two_step` against independent truth.

Its use beside a sliver, through :func:`~vesselmotion.vision.edges.measure_edges`, is tested
in test_edges.py on exactly rendered images.
"""

from math import erf

import numpy as np
import pytest

from vesselmotion.vision.camera import CameraModel
from vesselmotion.vision.two_step import crowding_separation, pixel_step


def test_the_pixel_step_model_is_a_blurred_step_integrated_over_a_square_pixel():
    """:func:`pixel_step` against brute force: a unit step at 0 across the direction theta,
    blurred by a Gaussian, averaged over 64 x 64 points of a square pixel centred at
    distance d (the closed form holds for any angle)."""
    g = (np.arange(64) + 0.5) / 64 - 0.5
    GX, GY = np.meshgrid(g, g)
    for theta, s in ((0.0, 0.7), (0.3, 0.5), (np.pi / 4, 0.9), (1.2, 0.35)):
        c, sn = abs(np.cos(theta)), abs(np.sin(theta))
        for d in (-1.7, -0.6, -0.2, 0.0, 0.35, 0.9, 1.6):
            u = d + GX * np.cos(theta) + GY * np.sin(theta)
            brute = np.mean([0.5 * (1 + erf(x / (s * np.sqrt(2)))) for x in u.ravel()])
            model = float(pixel_step(np.array(d), s, max(c, 0.05), max(sn, 0.05)))
            assert model == pytest.approx(brute, abs=2e-3), (theta, s, d)


def test_pixel_step_runs_from_zero_to_one_and_is_centred():
    """Far from the step the model is 0 and 1; at the step 1/2 (a symmetric footprint)."""
    for fa, fb in ((1.0, 0.05), (0.7, 0.7)):
        assert float(pixel_step(np.array(-6.0), 0.7, fa, fb)) == pytest.approx(0.0, abs=1e-9)
        assert float(pixel_step(np.array(6.0), 0.7, fa, fb)) == pytest.approx(1.0, abs=1e-9)
        assert float(pixel_step(np.array(0.0), 0.7, fa, fb)) == pytest.approx(0.5, abs=1e-9)


def test_crowding_separation_finds_the_parallel_neighbour_and_skips_the_rest():
    """Samples along y = 50 px (normal +y) beside a crowding segment along y = 53 px: the signed
    distance 3 where it runs beside them; NaN where they are 5 px or more from it; +inf within
    5 px of a crowding segment that crosses at a right angle (nothing parallel to fit)."""
    cam = CameraModel([[400.0, 0, 79.5], [0, 400.0, 59.5], [0, 0, 1]], [0, 0, 0, 0, 0], (160, 120))
    z = 2.0

    def seg(a_px, b_px):
        return [[(a_px[0] - 79.5) / 400 * z, (a_px[1] - 59.5) / 400 * z, z],
                [(b_px[0] - 79.5) / 400 * z, (b_px[1] - 59.5) / 400 * z, z]]

    crowd = np.array([seg((20, 53), (60, 53)), seg((100, 40), (100, 70))])  # parallel at +3; perpendicular
    xy = np.array([[30.0, 50.0], [80.0, 50.0], [98.0, 50.0], [130.0, 50.0]])
    normal = np.tile([0.0, 1.0], (4, 1))
    sep = crowding_separation(cam, xy, normal, crowd, 5.0)
    assert sep[0] == pytest.approx(3.0, abs=1e-6)
    assert np.isnan(sep[1]) and np.isnan(sep[3])
    assert np.isposinf(sep[2])
