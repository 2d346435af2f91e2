"""camera.json and OpenCV FileStorage readers/writers."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from vesselmotion.errors import FormatError
from vesselmotion.formats.camera import camera_from_dict, camera_to_dict, read_camera, write_camera_json
from vesselmotion.vision.camera import CameraModel
from shared_data import CHESSBOARD_DIR

LEFT_YML = CHESSBOARD_DIR / "left_intrinsics.yml"

GOOD = {
    "image_size": [1920, 1080],
    "camera_matrix": [[1500.0, 0, 963.2], [0, 1500.7, 537.4], [0, 0, 1]],
    "dist_coeffs": [-0.12, 0.05, 0.0004, -0.0003, 0.0],
    "rms_px": 0.21,
}


def _write(tmp_path, obj, name="camera.json"):
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return p


def test_reads_formats_md_example(tmp_path):
    cam = read_camera(_write(tmp_path, GOOD))
    assert cam.image_size_wh == (1920, 1080)
    assert cam.fx == 1500.0 and cam.fy == 1500.7 and cam.cx == 963.2 and cam.cy == 537.4
    np.testing.assert_array_equal(cam.dist_coeffs, GOOD["dist_coeffs"])
    assert cam.rms_px == 0.21


def test_round_trip(tmp_path):
    cam = CameraModel(np.array([[800.5, 0.0, 320.25], [0, 801.0, 240.5], [0, 0, 1]]),
                      np.arange(1, 9) * 1e-3, (640, 480), None)
    p = tmp_path / "out.json"
    write_camera_json(p, cam)
    back = read_camera(p)
    np.testing.assert_array_equal(back.camera_matrix, cam.camera_matrix)
    np.testing.assert_array_equal(back.dist_coeffs, cam.dist_coeffs)
    assert back.image_size_wh == (640, 480) and back.rms_px is None
    assert "rms_px" not in json.loads(p.read_text())
    assert camera_to_dict(back) == camera_to_dict(cam)


def test_shared_opencv_yaml():
    cam = read_camera(LEFT_YML)
    # Figures as printed in the file itself.
    assert cam.fx == pytest.approx(535.91573396163199, abs=1e-9)
    assert cam.fy == pytest.approx(535.91573396163199, abs=1e-9)
    assert cam.cx == pytest.approx(342.28315473308373, abs=1e-9)
    assert cam.cy == pytest.approx(235.57082909788173, abs=1e-9)
    assert cam.image_size_wh == (640, 480)
    np.testing.assert_allclose(cam.dist_coeffs, [-2.6637260909660682e-01, -3.8588898922304653e-02,
                                                 1.7831947042852964e-03, -2.8122100441115472e-04,
                                                 2.3839153080878486e-01], rtol=1e-12)
    assert cam.rms_px == pytest.approx(0.39259098975581364, rel=1e-12)


@pytest.mark.parametrize("ext", ["xml", "yaml", "json"])
def test_filestorage_written_by_opencv(tmp_path, ext):
    p = tmp_path / f"calib.{ext}"
    K = np.array([[700.0, 0, 330.0], [0, 702.0, 250.0], [0, 0, 1]])
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", np.array([[0.1, -0.2, 0.0, 0.0]]))
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.release()
    cam = read_camera(p)
    np.testing.assert_array_equal(cam.camera_matrix, K)
    np.testing.assert_array_equal(cam.dist_coeffs, [0.1, -0.2, 0, 0])
    assert cam.image_size_wh == (640, 480) and cam.rms_px is None


def test_filestorage_errors_name_the_file_field(tmp_path):
    p = tmp_path / "calib.yml"
    p.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                 "camera_matrix: [700., 0., 320., 0., 700., 240., 0., 0., 1.]\n"
                 "distortion_coefficients: [0.1, 0.2, 0.3]\n")
    with pytest.raises(FormatError) as e:
        read_camera(p)
    assert e.value.source == str(p) and e.value.field == "distortion_coefficients"
    assert "expected 4, 5, 8, 12 or 14 numbers, got 3" in str(e.value)
    p.write_text("%YAML:1.0\n---\nimage_width: 640\n"
                 "camera_matrix: [700., 0., 320., 0., 700., 240., 0., 0., 1.]\n"
                 "distortion_coefficients: [0.1, 0.2, 0.3, 0.4]\n")
    with pytest.raises(FormatError) as e:
        read_camera(p)
    assert e.value.field == "image_height" and "missing" in str(e.value)
    p.write_text("%YAML:1.0\n---\nimage_width: [640, 2\n")
    with pytest.raises(FormatError) as e:
        read_camera(p)
    assert e.value.source == str(p) and "FileStorage" in str(e.value)


def test_dist_coeffs_wrong_length_message(tmp_path):
    bad = dict(GOOD, dist_coeffs=[0.1, 0.2, 0.3])
    with pytest.raises(FormatError) as e:
        read_camera(_write(tmp_path, bad))
    assert str(e.value) == f"{tmp_path / 'camera.json'}: dist_coeffs: expected 4, 5, 8, 12 or 14 numbers, got 3"


@pytest.mark.parametrize("change, field, words", [
    ({"image_size": [1920]}, "image_size", "2 numbers"),
    ({"image_size": [0, 1080]}, "image_size[0]", ">= 1"),
    ({"image_size": [1920.5, 1080]}, "image_size[0]", "integer"),
    ({"camera_matrix": [[1, 0, 0], [0, 1, 0]]}, "camera_matrix", "3 rows"),
    ({"camera_matrix": [[1, 0, 0], [0, 1], [0, 0, 1]]}, "camera_matrix[1]", "3 numbers"),
    ({"camera_matrix": [[-5, 0, 0], [0, 1, 0], [0, 0, 1]]}, "camera_matrix", "fx, fy > 0"),
    ({"camera_matrix": [[5, 0, 0], [0, 5, 0], [0, 0, 2]]}, "camera_matrix", "[0, 0, 1]"),
    ({"camera_matrix": [[5, 0.1, 0], [0, 5, 0], [0, 0, 1]]}, "camera_matrix", "no skew"),
    ({"camera_matrix": [[5, 0, 0], [0, 5, "x"], [0, 0, 1]]}, "camera_matrix[1][2]", "a number"),
    ({"dist_coeffs": "none"}, "dist_coeffs", "list of numbers"),
    ({"dist_coeffs": [0, 0, True, 0]}, "dist_coeffs[2]", "a number"),
    ({"rms_px": -1}, "rms_px", ">= 0"),
])
def test_field_errors(tmp_path, change, field, words):
    with pytest.raises(FormatError) as e:
        read_camera(_write(tmp_path, dict(GOOD, **change)))
    assert e.value.source.endswith("camera.json")
    assert e.value.field == field
    assert words in e.value.expected


@pytest.mark.parametrize("key", ["image_size", "camera_matrix", "dist_coeffs"])
def test_missing_field(key):
    d = {k: v for k, v in GOOD.items() if k != key}
    with pytest.raises(FormatError) as e:
        camera_from_dict(d, source="<upload>")
    assert str(e.value) == f"<upload>: {key}: required field is missing"


def test_non_finite_refused(tmp_path):
    text = json.dumps(GOOD).replace("963.2", "NaN")
    with pytest.raises(FormatError) as e:
        read_camera(_write(tmp_path, text))
    assert e.value.field == "camera_matrix[0][2]" and "finite" in e.value.expected
    text = json.dumps(GOOD).replace("0.21", "Infinity")
    with pytest.raises(FormatError) as e:
        read_camera(_write(tmp_path, text))
    assert e.value.field == "rms_px"


def test_missing_file_bad_json_and_not_an_object(tmp_path):
    with pytest.raises(FormatError, match="file not found") as e:
        read_camera(tmp_path / "nope.json")
    assert e.value.source == str(tmp_path / "nope.json")
    with pytest.raises(FormatError, match="file not found"):
        read_camera(tmp_path / "nope.yml")
    with pytest.raises(FormatError) as e:
        read_camera(_write(tmp_path, '{"image_size": [1, 2],\n "camera_matrix": }'))
    assert e.value.field == "line 2 column 19" and "valid JSON" in e.value.expected
    with pytest.raises(FormatError, match="expected an object"):
        read_camera(_write(tmp_path, "[]"))
    with pytest.raises(FormatError, match="required field"):
        read_camera(_write(tmp_path, "{}"))     # the empty case
