"""Calibration: OpenCV's published chessboard figures, a synthetic ChArUco camera, board specs."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from vesselmotion.errors import CalibrationError
from vesselmotion.motion.rotations import matrix_from_rpy
from vesselmotion.vision.calibration import (
    BoardSpec,
    calibrate,
    detect_board,
    parse_board,
    parse_calibration_flags,
)

from shared_data import CHESSBOARD_DIR  # noqa: E402

DATA = CHESSBOARD_DIR
VIEW_NAMES = [f"left{i:02d}.jpg" for i in range(1, 15) if i != 10]

# OpenCV's modules/python/test/test_calibration.py (see the data folder's README.md).
PUBLISHED_RMS = 0.196334638034
PUBLISHED_K = np.array([[532.80992189, 0, 342.4952186], [0, 532.93346422, 233.8879292], [0, 0, 1]])
PUBLISHED_DIST = np.array([-0.281325576, 0.0291130406, 0.00121234330, -0.000140825372, 0.154865844])


@pytest.fixture(scope="module")
def chessboard_views():
    views = [(n, cv2.imread(str(DATA / n), cv2.IMREAD_GRAYSCALE)) for n in VIEW_NAMES]
    assert all(img is not None for _, img in views), "the shared chessboard images are missing"
    return views


def test_chessboard_reproduces_opencv_published_calibration(chessboard_views):
    result = calibrate(chessboard_views, parse_board("chessboard:9x6:1"), flags=0)
    assert abs(result.rms_px - PUBLISHED_RMS) < 0.01
    assert np.abs(result.camera.camera_matrix - PUBLISHED_K).sum() < 10
    assert np.abs(result.camera.dist_coeffs - PUBLISHED_DIST).sum() < 0.05
    assert result.camera.image_size_wh == (640, 480)
    assert result.camera.rms_px == pytest.approx(result.rms_px)
    assert result.used_views == tuple(VIEW_NAMES)
    assert [n for n, _ in result.per_view] == VIEW_NAMES
    assert result.skipped == ()
    # Overall RMS is the point-weighted mean of the per-view squared errors (54 corners each).
    per_view = np.array([e for _, e in result.per_view])
    assert np.sqrt(np.mean(per_view**2)) == pytest.approx(result.rms_px, rel=1e-3)
    assert result.suggested_drops == ()


def test_square_size_scales_nothing_but_extrinsics(chessboard_views):
    unit = calibrate(chessboard_views[:6], parse_board("chessboard:9x6:1"))
    metric = calibrate(chessboard_views[:6], parse_board("chessboard:9x6:0.025"))
    np.testing.assert_allclose(metric.camera.camera_matrix, unit.camera.camera_matrix, rtol=1e-4)


def test_fix_aspect_flag_gives_equal_focal_lengths(chessboard_views):
    result = calibrate(chessboard_views, parse_board("chessboard:9x6:1"),
                       parse_calibration_flags("fix-aspect,zero-tangent"))
    assert result.camera.fx == pytest.approx(result.camera.fy, rel=1e-12)
    assert result.camera.dist_coeffs[2:4] == pytest.approx([0.0, 0.0], abs=1e-15)
    assert abs(result.camera.fx - 533.0) < 10


def test_a_warped_view_is_suggested_for_dropping(chessboard_views):
    # Bend one view by a 3-px wave: corners are still found but no camera explains them.
    name, img = chessboard_views[0]
    h, w = img.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    bent = cv2.remap(img, u + 3 * np.sin(v / 25), v + 3 * np.cos(u / 31), cv2.INTER_LINEAR)
    views = [("bent.jpg", bent)] + chessboard_views[1:]
    result = calibrate(views, parse_board("chessboard:9x6:1"))
    rms = dict(result.per_view)
    median = np.median(list(rms.values()))
    assert rms["bent.jpg"] > 2 * median
    assert result.suggested_drops == ("bent.jpg",)


def test_views_without_board_are_skipped_with_a_reason(chessboard_views):
    blank = np.full((480, 640), 128, np.uint8)
    result = calibrate(chessboard_views[:4] + [("blank.png", blank), ("broken.png", None)],
                       parse_board("chessboard:9x6:1"))
    assert result.used_views == tuple(VIEW_NAMES[:4])
    assert dict(result.skipped) == {"blank.png": "chessboard not found",
                                    "broken.png": "not a readable image"}


@pytest.mark.parametrize("n_views", [0, 1, 2])
def test_fewer_than_three_views_is_refused(chessboard_views, n_views):
    with pytest.raises(CalibrationError, match="at least 3 views"):
        calibrate(chessboard_views[:n_views], parse_board("chessboard:9x6:1"))


def test_views_of_different_sizes_are_refused(chessboard_views):
    small = cv2.resize(chessboard_views[1][1], (320, 240))
    with pytest.raises(CalibrationError, match="320x240"):
        calibrate([chessboard_views[0], ("small.png", small)], parse_board("chessboard:9x6:1"))


def test_detect_board_finds_all_corners_or_none(chessboard_views):
    board = parse_board("chessboard:9x6:0.025")
    obj, img = detect_board(chessboard_views[0][1], board)
    assert obj.shape == (54, 3) and img.shape == (54, 2)
    # OpenCV's order: x along the 9 columns first, then y; square size 25 mm.
    np.testing.assert_allclose(obj[:2], [[0, 0, 0], [0.025, 0, 0]], atol=1e-7)
    np.testing.assert_allclose(obj[9], [0, 0.025, 0], atol=1e-7)
    assert detect_board(np.zeros((480, 640), np.uint8), board) is None
    charuco = parse_board("charuco:5x7:0.04:0.02:DICT_6X6_250")
    assert detect_board(np.full((480, 640), 255, np.uint8), charuco) is None


# --- board specs -------------------------------------------------------------------------


def test_parse_board_valid_specs():
    assert parse_board("chessboard:9x6:0.025") == BoardSpec("chessboard", 9, 6, 0.025)
    assert parse_board(" Charuco:5x7:0.04:0.02:dict_6x6_250 ") == BoardSpec(
        "charuco", 5, 7, 0.04, 0.02, "DICT_6X6_250"
    )


@pytest.mark.parametrize(
    "spec, fragment",
    [
        ("", "unknown board kind"),
        ("circles:4x11:0.02", "unknown board kind"),
        ("chessboard:9x6", "expected 3"),
        ("chessboard:9-6:0.025", "grid '9-6'"),
        ("chessboard:1x6:0.025", "at least 2"),
        ("chessboard:9x6:abc", "square size 'abc'"),
        ("chessboard:9x6:-1", "square size '-1'"),
        ("charuco:5x7:0.04:0.02", "expected 5"),
        ("charuco:5x7:0.04:0.05:DICT_6X6_250", "marker size 0.05 must be smaller"),
        ("charuco:5x7:0.04:0.02:DICT_9X9_1", "unknown ArUco dictionary"),
        ("charuco:20x20:0.04:0.02:DICT_4X4_50", "needs 200 markers"),
    ],
)
def test_parse_board_bad_specs_name_the_wrong_part(spec, fragment):
    with pytest.raises(CalibrationError, match="syntax|dictionary") as info:
        parse_board(spec)
    assert fragment in str(info.value)


def test_parse_calibration_flags():
    assert parse_calibration_flags("") == 0
    assert parse_calibration_flags(None) == 0
    assert parse_calibration_flags("fix-aspect, zero-tangent") == (
        cv2.CALIB_FIX_ASPECT_RATIO | cv2.CALIB_ZERO_TANGENT_DIST
    )
    with pytest.raises(CalibrationError, match="unknown calibration flag 'fix-everything'"):
        parse_calibration_flags("fix-aspect,fix-everything")


# --- synthetic ChArUco calibration ------------------------------------------------------

TRUE_K = np.array([[700.0, 0, 402.0], [0, 700.0, 298.0], [0, 0, 1]])
TRUE_DIST = np.array([-0.12, 0.03, 0.0, 0.0, 0.0])
SIZE_WH = (800, 600)
PX_PER_M = 2500.0  # 100 px per 40-mm square in the flat board image
MARGIN_PX = 20


def _render_view(flat, R, t):
    """The board as the true camera sees it at pose (R, t): trace every pixel's ray.

    Each output pixel is undistorted to its ray, the ray is cut with the board plane
    z = 0 in board axes, and the flat board image is sampled there. This is the exact
    inverse of ``cv2.projectPoints`` with the true K and distortion.
    """
    w, h = SIZE_WH
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    px = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    n = cv2.undistortPoints(px, TRUE_K, TRUE_DIST, None, None, None, crit).reshape(-1, 2)
    rays = np.column_stack([n, np.ones(len(n))])
    r3 = R[:, 2]
    s = (r3 @ t) / (rays @ r3)  # the ray's scale where it meets the board plane
    board_m = (s[:, None] * rays - t) @ R
    map_x = (board_m[:, 0] * PX_PER_M + MARGIN_PX - 0.5).reshape(h, w).astype(np.float32)
    map_y = (board_m[:, 1] * PX_PER_M + MARGIN_PX - 0.5).reshape(h, w).astype(np.float32)
    return cv2.remap(flat, map_x, map_y, cv2.INTER_LINEAR, borderValue=255)


def test_synthetic_charuco_calibration_recovers_the_camera():
    board = parse_board("charuco:5x7:0.04:0.02:DICT_6X6_250")
    flat_wh = (int(5 * 0.04 * PX_PER_M) + 2 * MARGIN_PX, int(7 * 0.04 * PX_PER_M) + 2 * MARGIN_PX)
    flat = board.charuco_board().generateImage(flat_wh, marginSize=MARGIN_PX)
    rng = np.random.default_rng(3)
    centre = np.array([0.10, 0.14, 0.0])  # board centre in board axes
    views = []
    for k in range(12):
        R = matrix_from_rpy(np.radians(rng.uniform([-30, -30, -20], [30, 30, 20])))
        t = rng.uniform([-0.12, -0.08, 0.33], [0.12, 0.08, 0.42]) - R @ centre
        views.append((f"view{k}", _render_view(flat, R, t)))
    result = calibrate(views, board)
    cam = result.camera
    assert len(result.used_views) == 12
    assert cam.fx == pytest.approx(700.0, rel=0.01)
    assert cam.fy == pytest.approx(700.0, rel=0.01)
    assert abs(cam.cx - 402.0) < 3 and abs(cam.cy - 298.0) < 3
    assert cam.dist_coeffs[0] == pytest.approx(-0.12, abs=0.02)
    assert result.rms_px < 0.3
