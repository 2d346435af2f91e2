"""Sub-pixel edge location against exactly rendered edges: no pixel-locking bias."""

import math

import numpy as np
import pytest

from vesselmotion.vision.edges import _profile_peaks


def _edge_image(x0: float, blur_px: float, dark: float = 60.0, bright: float = 180.0, size=(24, 48)):
    """A vertical step at x = x0 (pixel centres at integers): each pixel's value is the exact
    integral over its area of the step blurred by a Gaussian of ``blur_px`` (closed form)."""
    s = blur_px * math.sqrt(2.0)

    def integral(u):  # antiderivative of the blurred step's brightness fraction
        z = (u - x0) / s
        return (u - x0) * 0.5 * (1 + math.erf(z)) + blur_px / math.sqrt(2 * math.pi) * math.exp(-z * z)

    row = np.array([dark + (bright - dark) * (integral(x + 0.5) - integral(x - 0.5)) for x in range(size[1])])
    return np.tile(row, (size[0], 1)).astype(np.float32)


@pytest.mark.parametrize("blur_px", [0.5, 0.7, 1.0])
def test_edge_position_is_unbiased_at_every_subpixel_phase(blur_px):
    errors = []
    for phase in np.linspace(0.0, 1.0, 21):
        x0 = 24.0 + phase
        offset, strength, sign, valid = _profile_peaks(
            _edge_image(x0, blur_px), np.array([[24.0, 12.0]]), np.array([[1.0, 0.0]]), 4.0, np.array([1]))
        assert valid[0] and sign[0] == 1 and strength[0] > 0
        errors.append(24.0 + offset[0] - x0)
    # A thresholded centroid in a window fixed at the whole-pixel peak is pulled by
    # 0.012-0.026 px at these blurs.
    assert max(abs(e) for e in errors) < 0.005


def test_oblique_normal_and_dark_to_bright_polarity():
    # The same edge seen along a normal at 30 deg to it: the distance along the normal is the
    # perpendicular distance / cos(30 deg); a bright-to-dark edge (polarity -1) is found too.
    x0 = 24.37
    img = _edge_image(x0, 0.7)
    n = np.array([[math.cos(math.radians(30)), math.sin(math.radians(30))]])
    off, _, _, valid = _profile_peaks(img, np.array([[24.0, 12.0]]), n, 4.0, np.array([1]))
    assert valid[0]
    assert off[0] * n[0, 0] == pytest.approx(x0 - 24.0, abs=0.003)
    off2, _, sign2, valid2 = _profile_peaks(img[:, ::-1].copy(), np.array([[47 - 24.0, 12.0]]),
                                           np.array([[1.0, 0.0]]), 4.0, np.array([-1]))
    assert valid2[0] and sign2[0] == -1
    assert (47 - 24.0) + off2[0] == pytest.approx(47 - x0, abs=0.003)


def test_a_parallel_edge_three_pixels_away_does_not_capture_it():
    # A thin bright bar: rising edge at 24.3, falling edge at 27.3 (a narrow face seen edge-on).
    img = _edge_image(24.3, 0.7) - _edge_image(27.3, 0.7) + 60.0
    off, _, _, valid = _profile_peaks(img, np.array([[24.0, 12.0]]), np.array([[1.0, 0.0]]), 4.0, np.array([1]))
    assert valid[0]
    assert abs(24.0 + off[0] - 24.3) < 0.15


def test_background_texture_pulls_the_signed_centroid_less_than_a_clipped_one(monkeypatch):
    """A face (120) over a textured background (60, zero-mean texture of 6 DN rms, 1 px
    grain) that it covers: every profile's texture is different. Clipped at zero, the
    texture's gradients of the edge's sign all pull the point towards the background; kept
    signed, they largely cancel."""
    import cv2

    import vesselmotion.vision.edges as edges

    rng = np.random.default_rng(5)
    m = 6000

    def mean_errors():
        out = []
        for phase in (0.0, 0.25, 0.5, 0.75):
            x0 = 24.0 + phase
            img = _edge_image(x0, 0.7, 60.0, 120.0, size=(m, 48))
            tex = cv2.GaussianBlur(rng.normal(0, 1, img.shape).astype(np.float32), (0, 0), sigmaX=1.0, sigmaY=0.01)
            tex *= 6.0 / tex.std()
            seen = 1.0 - (img - 60.0) / 60.0  # where the face does not cover the background
            xy = np.column_stack([np.full(m, 24.0), np.arange(m, dtype=float)])
            off, _, _, valid = _profile_peaks((img + tex * seen).astype(np.float32), xy,
                                              np.tile([1.0, 0.0], (m, 1)), 4.0, np.ones(m))
            out.append(np.mean(24.0 + off[valid] - x0))
        return np.array(out)

    signed = mean_errors()
    # A threshold below any profile's minimum makes every profile "hold an opposite step":
    # the gradient is then clipped at zero everywhere, as before.
    monkeypatch.setattr(edges, "CENTROID_OPPOSITE_STEP", -1.0)
    clipped = mean_errors()
    assert np.all(clipped < -0.012)  # towards the background, at every phase
    assert np.max(np.abs(signed)) < 0.013
    assert np.mean(np.abs(signed)) < 0.7 * np.mean(np.abs(clipped))
