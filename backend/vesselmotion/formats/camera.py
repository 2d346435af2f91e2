"""camera.json and OpenCV FileStorage calibrations <-> :class:`CameraModel`.

camera.json (../shared/formats.md)::

    {"image_size": [w, h], "camera_matrix": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],
     "dist_coeffs": [k1, k2, p1, p2, ...], "rms_px": 0.21}

OpenCV FileStorage (YAML/XML/JSON written by ``calibrateCamera`` tools) is read with
``cv2.FileStorage``: ``camera_matrix``, ``distortion_coefficients``, ``image_width``,
``image_height`` and, when present, ``avg_reprojection_error`` (taken as ``rms_px``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

from ..errors import FormatError
from ..vision.camera import CameraModel
from ._fields import (
    expect_int,
    expect_mapping,
    expect_matrix,
    expect_number,
    expect_vector,
    parse_json,
    read_text_file,
    require,
    write_json_file,
)

__all__ = ["read_camera", "camera_from_dict", "camera_to_dict", "write_camera_json"]

_DIST_LENGTHS = (4, 5, 8, 12, 14)
_FILESTORAGE_SUFFIXES = (".yml", ".yaml", ".xml")


def camera_from_dict(d, source: str = "<camera>") -> CameraModel:
    """Validate a parsed camera.json object and build the camera.

    Parameters
    ----------
    d : mapping
        The parsed JSON object.
    source : str
        Name used in error messages (the file name, "<upload>"...).

    Raises
    ------
    FormatError
        Naming the field and what was expected.
    """
    d = expect_mapping(d, source, "")
    size = expect_vector(require(d, "image_size", source), source, "image_size", 2)
    w = expect_int(size[0], source, "image_size[0]", minimum=1)
    h = expect_int(size[1], source, "image_size[1]", minimum=1)
    K = expect_matrix(require(d, "camera_matrix", source), source, "camera_matrix", (3, 3))
    _check_intrinsics(K, source, "camera_matrix")
    dist = expect_vector(require(d, "dist_coeffs", source), source, "dist_coeffs", _DIST_LENGTHS)
    rms = d.get("rms_px")
    rms_px = None if rms is None else expect_number(rms, source, "rms_px", nonnegative=True)
    try:
        return CameraModel(K, dist, (w, h), rms_px)
    except ValueError as exc:
        # The model's own invariants, should they ever be stricter than the checks above.
        raise FormatError(source, "", str(exc)) from None


def _check_intrinsics(K: np.ndarray, source: str, field: str) -> None:
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise FormatError(source, field, f"expected fx, fy > 0, got fx={K[0, 0]:g}, fy={K[1, 1]:g}")
    if K[0, 1] != 0 or K[1, 0] != 0 or not np.array_equal(K[2], [0, 0, 1]):
        # OpenCV's projection (every calibration and solver here) has no skew term.
        raise FormatError(source, field, "expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)")


def camera_to_dict(cam: CameraModel) -> dict:
    """The camera.json object of a camera (plain lists and floats)."""
    out = {
        "image_size": [int(cam.image_size_wh[0]), int(cam.image_size_wh[1])],
        "camera_matrix": [[float(v) for v in row] for row in cam.camera_matrix],
        "dist_coeffs": [float(v) for v in cam.dist_coeffs],
    }
    if cam.rms_px is not None:
        out["rms_px"] = float(cam.rms_px)
    return out


def write_camera_json(path, cam: CameraModel) -> None:
    """Write camera.json (atomically)."""
    write_json_file(path, camera_to_dict(cam))


def read_camera(path) -> CameraModel:
    """Read a camera from camera.json or an OpenCV FileStorage file.

    ``.yml``, ``.yaml`` and ``.xml`` files, and JSON files in FileStorage's layout (with
    ``distortion_coefficients`` instead of ``dist_coeffs``), are read with
    ``cv2.FileStorage``; anything else is read as camera.json.

    Raises
    ------
    FormatError
        The file is missing, unreadable, or a field is malformed (the message names it).
    """
    p = Path(path)
    if p.suffix.lower() in _FILESTORAGE_SUFFIXES:
        read_text_file(p)  # a missing or binary file fails here with a clear message
        return _read_filestorage(p)
    text, source = read_text_file(p)
    if text.lstrip().startswith(("%YAML", "<?xml")):
        return _read_filestorage(p)
    d = parse_json(text, source)
    if isinstance(d, Mapping) and "dist_coeffs" not in d and "distortion_coefficients" in d:
        return _read_filestorage(p)
    return camera_from_dict(d, source)


def _read_filestorage(p: Path) -> CameraModel:
    source = str(p)
    try:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        # OpenCV raises SystemError wrapping cv2.error on a parse error; keep its reason.
        reason = str(exc.__cause__ or exc).strip().splitlines()[-1]
        raise FormatError(source, "", f"a readable OpenCV FileStorage file ({reason})") from None
    if not fs.isOpened():
        raise FormatError(source, "", "a readable OpenCV FileStorage file (YAML/XML/JSON)")
    try:
        K = _fs_matrix(fs, "camera_matrix", source)
        d = {
            # A plain list of 9 numbers is the row-major matrix.
            "camera_matrix": K.reshape(3, 3) if K.size == 9 else K,
            "dist_coeffs": _fs_matrix(fs, "distortion_coefficients", source).reshape(-1),
            "image_size": [_fs_number(fs, "image_width", source), _fs_number(fs, "image_height", source)],
        }
        if not fs.getNode("avg_reprojection_error").empty():
            d["rms_px"] = _fs_number(fs, "avg_reprojection_error", source)
    finally:
        fs.release()
    field_names = {"dist_coeffs": "distortion_coefficients", "rms_px": "avg_reprojection_error"}
    try:
        return camera_from_dict(d, source)
    except FormatError as exc:
        # Name the field as it is spelled in this file, not as in camera.json.
        head, _, tail = exc.field.partition("[")
        if head == "image_size" and tail:
            name = "image_width" if tail.startswith("0") else "image_height"
        else:
            name = field_names.get(head, head) + (f"[{tail}" if tail else "")
        raise FormatError(source, name, exc.expected) from None


def _fs_matrix(fs, key: str, source: str) -> np.ndarray:
    node = fs.getNode(key)
    if node.empty():
        raise FormatError(source, key, "required field is missing")
    if node.isMap():
        m = node.mat()
        if m is None:
            raise FormatError(source, key, "expected an opencv-matrix")
        return np.asarray(m, dtype=float)
    if node.isSeq():
        vals = [node.at(i) for i in range(node.size())]
        if all(v.isReal() or v.isInt() for v in vals):
            return np.array([v.real() for v in vals], dtype=float)
    raise FormatError(source, key, "expected an opencv-matrix or a list of numbers")


def _fs_number(fs, key: str, source: str) -> float:
    node = fs.getNode(key)
    if node.empty():
        raise FormatError(source, key, "required field is missing")
    if not (node.isReal() or node.isInt()):
        raise FormatError(source, key, "expected a number")
    return float(node.real())
