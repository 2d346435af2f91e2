"""Camera calibration from views of a chessboard or a ChArUco board.

A board is named by a one-line spec (:func:`parse_board`), found in each greyscale view
(:func:`detect_board`) and the views are combined by OpenCV's ``calibrateCamera``
(:func:`calibrate`) into a :class:`~vesselmotion.vision.camera.CameraModel`.

Board axes: origin at the board's first inner corner (chessboard) or its top-left outer
corner (ChArUco, OpenCV's convention), x along the rows, y along the columns, z = 0 on
the board; units are those of the square size (metres in this project).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import CalibrationError
from .camera import CameraModel

__all__ = [
    "BoardSpec",
    "CalibrationResult",
    "CALIB_FLAG_NAMES",
    "parse_board",
    "parse_calibration_flags",
    "detect_board",
    "calibrate",
    "DROP_FACTOR",
]

_CHESSBOARD_SYNTAX = "chessboard:COLSxROWS:SQUARE_M (inner corners), e.g. chessboard:9x6:0.025"
_CHARUCO_SYNTAX = (
    "charuco:SQUARESXxSQUARESY:SQUARE_M:MARKER_M:DICT, e.g. charuco:5x7:0.04:0.02:DICT_6X6_250"
)

# A 5x5 window, 30 iterations, eps 0.1: OpenCV's own calibration test. On the reference
# chessboard set an 11x11 window doubles the RMS (0.40 px instead of 0.196 px).
_SUBPIX_WIN = (5, 5)
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.1)

# A view must contribute enough corners to constrain its own pose (6 unknowns) and add
# information about the intrinsics; fewer ChArUco corners than this make the view useless.
_MIN_CORNERS_PER_VIEW = 6
_MIN_VIEWS = 3
# Views whose RMS exceeds this multiple of the median per-view RMS are suggested for removal.
DROP_FACTOR = 2.0

CALIB_FLAG_NAMES: dict[str, int] = {
    "fix-aspect": cv2.CALIB_FIX_ASPECT_RATIO,
    "zero-tangent": cv2.CALIB_ZERO_TANGENT_DIST,
    "fix-principal-point": cv2.CALIB_FIX_PRINCIPAL_POINT,
    "fix-k1": cv2.CALIB_FIX_K1,
    "fix-k2": cv2.CALIB_FIX_K2,
    "fix-k3": cv2.CALIB_FIX_K3,
    "fix-k4": cv2.CALIB_FIX_K4,
    "fix-k5": cv2.CALIB_FIX_K5,
    "fix-k6": cv2.CALIB_FIX_K6,
    "rational": cv2.CALIB_RATIONAL_MODEL,
    "thin-prism": cv2.CALIB_THIN_PRISM_MODEL,
    "tilted": cv2.CALIB_TILTED_MODEL,
}


@dataclass(frozen=True)
class BoardSpec:
    """A calibration board.

    Attributes
    ----------
    kind : str
        ``"chessboard"`` or ``"charuco"``.
    cols, rows : int
        Chessboard: inner corners per row and per column. ChArUco: squares along x and y.
    square_m : float
        Side of one square, metres.
    marker_m : float or None
        ChArUco only: side of one ArUco marker, metres (< ``square_m``).
    dictionary : str or None
        ChArUco only: OpenCV's predefined dictionary name, e.g. ``"DICT_6X6_250"``.
    """

    kind: str
    cols: int
    rows: int
    square_m: float
    marker_m: float | None = None
    dictionary: str | None = None

    def chessboard_points_m(self) -> np.ndarray:
        """Inner-corner positions (cols*rows, 3) in board axes, metres, in OpenCV's order."""
        pts = np.zeros((self.cols * self.rows, 3), np.float32)
        pts[:, :2] = np.indices((self.cols, self.rows)).T.reshape(-1, 2) * self.square_m
        return pts

    def charuco_board(self) -> cv2.aruco.CharucoBoard:
        """The OpenCV ``CharucoBoard`` object of a ``charuco`` spec."""
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(
            (self.cols, self.rows), self.square_m, self.marker_m, dictionary
        )


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes
    ----------
    camera : CameraModel
        The calibrated camera (its ``rms_px`` is set).
    rms_px : float
        Overall RMS reprojection error over all corners of all used views, pixels.
    per_view : tuple of (str, float)
        (view name, RMS reprojection error of that view in pixels), used views only.
    used_views : tuple of str
        Names of the views that took part, in input order.
    skipped : tuple of (str, str)
        (view name, reason) for views that could not be used.
    suggested_drops : tuple of str
        Views whose RMS is more than ``DROP_FACTOR`` (2) times the median per-view RMS:
        likely blurred, mis-detected or badly lit; recalibrate without them.
    """

    camera: CameraModel
    rms_px: float
    per_view: tuple[tuple[str, float], ...]
    used_views: tuple[str, ...]
    skipped: tuple[tuple[str, str], ...]
    suggested_drops: tuple[str, ...]


def parse_board(spec: str) -> BoardSpec:
    """Parse a board spec: ``chessboard:9x6:0.025`` or ``charuco:5x7:0.04:0.02:DICT_6X6_250``.

    Raises
    ------
    CalibrationError
        Naming the part that is wrong and showing the expected syntax.
    """
    parts = [p.strip() for p in str(spec).strip().split(":")]
    kind = parts[0].lower()
    if kind == "chessboard":
        return _parse_chessboard(parts, spec)
    if kind == "charuco":
        return _parse_charuco(parts, spec)
    raise CalibrationError(
        f"board spec {spec!r}: unknown board kind {parts[0]!r}; syntax "
        f"{_CHESSBOARD_SYNTAX} or {_CHARUCO_SYNTAX}"
    )


def _parse_chessboard(parts: list[str], spec: str) -> BoardSpec:
    if len(parts) != 3:
        raise CalibrationError(
            f"board spec {spec!r}: expected 3 ':'-separated parts, got {len(parts)}; "
            f"syntax {_CHESSBOARD_SYNTAX}"
        )
    cols, rows = _parse_grid(parts[1], spec, _CHESSBOARD_SYNTAX, minimum=2)
    square = _parse_length(parts[2], "square size", spec, _CHESSBOARD_SYNTAX)
    return BoardSpec("chessboard", cols, rows, square)


def _parse_charuco(parts: list[str], spec: str) -> BoardSpec:
    if len(parts) != 5:
        raise CalibrationError(
            f"board spec {spec!r}: expected 5 ':'-separated parts, got {len(parts)}; "
            f"syntax {_CHARUCO_SYNTAX}"
        )
    cols, rows = _parse_grid(parts[1], spec, _CHARUCO_SYNTAX, minimum=3)
    square = _parse_length(parts[2], "square size", spec, _CHARUCO_SYNTAX)
    marker = _parse_length(parts[3], "marker size", spec, _CHARUCO_SYNTAX)
    if marker >= square:
        raise CalibrationError(
            f"board spec {spec!r}: marker size {marker} must be smaller than the square "
            f"size {square}; syntax {_CHARUCO_SYNTAX}"
        )
    name = parts[4].upper()
    if not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
        raise CalibrationError(
            f"board spec {spec!r}: unknown ArUco dictionary {parts[4]!r} (e.g. DICT_4X4_50, "
            f"DICT_6X6_250, DICT_APRILTAG_36H11); syntax {_CHARUCO_SYNTAX}"
        )
    n_markers = (cols * rows) // 2
    available = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)).bytesList.shape[0]
    if n_markers > available:
        raise CalibrationError(
            f"board spec {spec!r}: a {cols}x{rows} board needs {n_markers} markers but "
            f"{name} has only {available}; choose a larger dictionary"
        )
    return BoardSpec("charuco", cols, rows, square, marker, name)


def _parse_grid(text: str, spec: str, syntax: str, minimum: int) -> tuple[int, int]:
    try:
        a, b = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CalibrationError(
            f"board spec {spec!r}: grid {text!r} is not COLSxROWS (two integers); syntax {syntax}"
        ) from None
    if a < minimum or b < minimum:
        raise CalibrationError(
            f"board spec {spec!r}: grid {text!r} needs at least {minimum} per side; syntax {syntax}"
        )
    return a, b


def _parse_length(text: str, what: str, spec: str, syntax: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value) or value <= 0:
        raise CalibrationError(
            f"board spec {spec!r}: {what} {text!r} must be a positive number (metres); "
            f"syntax {syntax}"
        )
    return value


def parse_calibration_flags(names: str | list[str] | None) -> int:
    """OpenCV ``calibrateCamera`` flags from names such as ``"fix-aspect,zero-tangent"``.

    Known names are the keys of :data:`CALIB_FLAG_NAMES`; an empty string or None gives 0.
    """
    if names is None:
        return 0
    items = names.split(",") if isinstance(names, str) else list(names)
    flags = 0
    for raw in items:
        name = raw.strip().lower()
        if not name:
            continue
        if name not in CALIB_FLAG_NAMES:
            raise CalibrationError(
                f"unknown calibration flag {raw!r}; known: {', '.join(CALIB_FLAG_NAMES)}"
            )
        flags |= CALIB_FLAG_NAMES[name]
    return flags


def _as_grey(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.ndim == 3 and img.shape[2] == 1:
        return img[:, :, 0]
    if img.ndim != 2:
        raise CalibrationError(f"an image must be (H, W) greyscale or (H, W, 3), got {img.shape}")
    return img


def detect_board(image_grey: np.ndarray, board: BoardSpec) -> tuple[np.ndarray, np.ndarray] | None:
    """Find the board's corners in one view.

    Parameters
    ----------
    image_grey : ndarray, shape (H, W), uint8
        The view (a BGR image is converted).
    board : BoardSpec

    Returns
    -------
    (object_pts, image_pts) or None
        ``object_pts`` (N, 3) float32 in board axes, metres; ``image_pts`` (N, 2) float32
        raw pixels. None when the board is not found (for ChArUco: fewer than 6
        corners, or all on one line).
    """
    grey = _as_grey(image_grey)
    if board.kind == "chessboard":
        return _detect_chessboard(grey, board)
    return _detect_charuco(grey, board)


def _detect_chessboard(grey: np.ndarray, board: BoardSpec):
    found, corners = cv2.findChessboardCorners(grey, (board.cols, board.rows))
    if not found:
        return None
    corners = cv2.cornerSubPix(grey, corners, _SUBPIX_WIN, (-1, -1), _SUBPIX_CRITERIA)
    return board.chessboard_points_m(), corners.reshape(-1, 2).astype(np.float32)


def _detect_charuco(grey: np.ndarray, board: BoardSpec):
    cv_board = board.charuco_board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(cv_board).detectBoard(grey)
    if corners is None or ids is None or len(ids) < _MIN_CORNERS_PER_VIEW:
        return None
    obj, img = cv_board.matchImagePoints(corners, ids)
    obj = obj.reshape(-1, 3).astype(np.float32)
    # Corners along one line (a single row seen) give no homography and break calibrateCamera.
    sv = np.linalg.svd(obj[:, :2] - obj[:, :2].mean(axis=0), compute_uv=False)
    if sv[1] < 1e-6 * sv[0]:
        return None
    return obj, img.reshape(-1, 2).astype(np.float32)


def calibrate(images, board: BoardSpec, flags: int = 0) -> CalibrationResult:
    """Calibrate one camera from several views of a board.

    Parameters
    ----------
    images : list of (str, ndarray)
        (view name, greyscale image (H, W)); all views must have the same size.
    board : BoardSpec
    flags : int
        OpenCV ``CALIB_*`` flags (see :func:`parse_calibration_flags`); 0 estimates
        fx, fy, cx, cy and (k1, k2, p1, p2, k3).

    Raises
    ------
    CalibrationError
        Fewer than 3 views in which the board was found, or views of different sizes.
    """
    views, skipped, size_wh = _collect_views(images, board)
    if len(views) < _MIN_VIEWS:
        reasons = "; ".join(f"{n}: {r}" for n, r in skipped) or "no images given"
        raise CalibrationError(
            f"calibration needs the board in at least {_MIN_VIEWS} views, found it in "
            f"{len(views)} ({reasons}); check the board spec and add views"
        )
    names = [n for n, _, _ in views]
    obj = [o for _, o, _ in views]
    img = [i for _, _, i in views]
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            obj, img, size_wh, np.eye(3), np.zeros(5), flags=int(flags)
        )
    except cv2.error as err:
        raise CalibrationError(f"OpenCV calibrateCamera failed: {err.err or err}") from None
    per_view = tuple(
        (n, _view_rms_px(o, i, K, dist, r, t))
        for n, o, i, r, t in zip(names, obj, img, rvecs, tvecs)
    )
    median = float(np.median([e for _, e in per_view]))
    drops = tuple(n for n, e in per_view if e > DROP_FACTOR * median)
    camera = CameraModel(K, _trim_dist(dist, flags), size_wh, float(rms))
    return CalibrationResult(camera, float(rms), per_view, tuple(names), tuple(skipped), drops)


def _collect_views(images, board: BoardSpec):
    views, skipped, size_wh = [], [], None
    for name, image in images:
        if image is None:
            skipped.append((name, "not a readable image"))
            continue
        grey = _as_grey(image)
        wh = (int(grey.shape[1]), int(grey.shape[0]))
        if size_wh is None:
            size_wh = wh
        elif wh != size_wh:
            raise CalibrationError(
                f"view {name!r} is {wh[0]}x{wh[1]} but earlier views are "
                f"{size_wh[0]}x{size_wh[1]}; calibrate each camera/resolution separately"
            )
        found = detect_board(grey, board)
        if found is None:
            skipped.append((name, f"{board.kind} not found"))
            continue
        views.append((name, found[0], found[1]))
    return views, skipped, size_wh


def _trim_dist(dist, flags: int) -> np.ndarray:
    """Keep only the coefficients of the model the flags selected (OpenCV may pad to 14)."""
    d = np.asarray(dist, dtype=float).reshape(-1)
    if flags & cv2.CALIB_TILTED_MODEL:
        n = 14
    elif flags & cv2.CALIB_THIN_PRISM_MODEL:
        n = 12
    elif flags & cv2.CALIB_RATIONAL_MODEL:
        n = 8
    else:
        n = 5
    return d[: min(n, d.size)]


def _view_rms_px(obj, img, K, dist, rvec, tvec) -> float:
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    err = proj.reshape(-1, 2) - np.asarray(img).reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
