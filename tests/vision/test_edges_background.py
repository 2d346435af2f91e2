"""Silhouettes against a textured background, corrected with a background plate.

The images are rendered exactly, as a camera forms them: a fine grid (8 x 8 sub-pixels per
pixel) holds a flat face beside a smooth random background texture, it is blurred by a
Gaussian (the optics) and then integrated into pixels. The plate is the same render without
the face. No 8-bit rounding: the figures are the estimator's, not the quantiser's.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vesselmotion.vision.camera import CameraModel
from scipy.special import ndtr

from vesselmotion.vision.edges import EdgeSearch, _background_corrected, _profile_peaks, measure_edges

SUB = 8
H, W = 40, 48


def _render(x0: float, seed: int, face: float | None = 76.0, blur_px: float = 0.7, texture_dn: float = 2.5):
    """(image, plate): a face for x < x0 (pixel centres at integers) beside a textured floor."""
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((H * SUB, W * SUB)).astype(np.float32)
    tex = cv2.GaussianBlur(noise, (0, 0), 3.0 * SUB)  # details of a few pixels, as the bench's floor
    floor = 90.0 + texture_dn * tex / tex.std()
    x = (np.arange(W * SUB) + 0.5) / SUB - 0.5  # fine-pixel centres in pixel coordinates
    scene = floor.copy()
    if face is not None:
        # The face's coverage of each fine column, exact for the one the edge crosses.
        cover = np.clip((x0 - (x - 0.5 / SUB)) * SUB, 0.0, 1.0).astype(np.float32)
        scene = face * cover + floor * (1 - cover)

    def camera(img):
        blurred = cv2.GaussianBlur(img, (0, 0), blur_px * SUB)
        return blurred.reshape(H, SUB, W, SUB).mean(axis=(1, 3)).astype(np.float32)

    return camera(scene), camera(floor)


def _errors(x0: float, seed: int, with_plate: bool):
    image, plate = _render(x0, seed)
    rows = np.arange(8.0, H - 8.0)
    xy = np.column_stack([np.full(rows.size, 24.0), rows])
    normal = np.tile([1.0, 0.0], (rows.size, 1))
    off, _, _, valid = _profile_peaks(image, xy, normal, 4.0, np.full(rows.size, 1.0), None,
                                      plate if with_plate else None, np.ones(rows.size) if with_plate else None)
    assert valid.all()
    return 24.0 + off - x0


def test_a_plate_takes_the_background_texture_out_of_a_silhouette():
    """Without the plate the texture beside the edge moves each point by up to 0.3 px and each
    line (its points' mean) by up to 0.11 px, 0.048 px on average; with it, by 0.006 px at
    most, 0.002 px on average."""
    raw, fixed = [], []
    for seed in range(6):
        for x0 in (24.1, 24.45, 23.8):
            raw.append(_errors(x0, seed, False).mean())
            fixed.append(_errors(x0, seed, True).mean())
    raw, fixed = np.abs(raw), np.abs(fixed)
    assert raw.max() > 0.05  # the texture's pull is real here
    assert fixed.max() < 0.008
    assert fixed.mean() < raw.mean() / 10


def test_on_a_plain_background_the_plate_changes_nothing_that_matters():
    image, plate = _render(24.3, 0, texture_dn=0.0)
    xy, n = np.array([[24.0, 20.0]]), np.array([[1.0, 0.0]])
    a = _profile_peaks(image, xy, n, 4.0, np.array([1.0]))[0]
    b = _profile_peaks(image, xy, n, 4.0, np.array([1.0]), None, plate, np.array([1.0]))[0]
    assert abs(24.0 + a[0] - 24.3) < 0.003 and abs(24.0 + b[0] - 24.3) < 0.003


def test_the_correction_model_is_exact_for_a_linear_background():
    """I = F (1 - B) + G*(f H) with f linear: the corrected profile is the same edge against a
    uniform background, whatever the background's slope."""
    sigma, F, f0, f1 = 0.8, 60.0, 100.0, 4.0
    u = np.linspace(-5, 5, 201)[None, :]
    B = ndtr(u / sigma)
    gauss = np.exp(-0.5 * (u / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi))
    image = F * (1 - B) + f0 * B + f1 * (u * B + sigma**2 * gauss)  # closed form of the blurred product
    plate = f0 + f1 * u
    out = _background_corrected(image.astype(np.float32), plate.astype(np.float32), u.astype(np.float32),
                                np.array([1.0], np.float32), sigma)
    assert out == pytest.approx(F * (1 - B) + f0 * B, abs=1e-3)


def test_edges_with_the_target_on_both_sides_are_not_corrected_and_a_wrong_sized_plate_is_refused():
    cam = CameraModel(np.array([[1000.0, 0, 23.5], [0, 1000.0, 19.5], [0, 0, 1]]), np.zeros(5), (W, H))
    image, plate = _render(24.3, 2)
    # The edge x = 24.3 px at 1 m: a vertical segment in camera axes.
    X = (24.3 - 23.5) / 1000.0
    ends = np.array([[[X, -0.012, 1.0], [X, 0.012, 1.0]]])
    # The segment runs down the image (+y): its sample normals point to -x, where the face is
    # (the intensity falls along them: polarity -1) and the background is on the other side.
    plain = measure_edges(image, cam, ends, EdgeSearch(), [-1.0])
    inner = measure_edges(image, cam, ends, EdgeSearch(), [-1.0], None, plate, [0.0])
    sil = measure_edges(image, cam, ends, EdgeSearch(), [-1.0], None, plate, [-1.0])
    wrong = measure_edges(image, cam, ends, EdgeSearch(), [-1.0], None, plate, [1.0])
    assert inner[0].offset == plain[0].offset
    err = {k: abs(abs(v[0].offset) - 24.3) for k, v in (("plain", plain), ("sil", sil), ("wrong", wrong))}
    assert err["sil"] < 0.008 and err["sil"] < err["plain"] / 5, err
    assert err["wrong"] > 2 * err["sil"], err  # the side matters
    with pytest.raises(ValueError, match="background plate is 24x20 px but the image 48x40"):
        measure_edges(image, cam, ends, EdgeSearch(), [-1.0], None, plate[:20, :24], [-1.0])
