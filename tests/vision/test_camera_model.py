"""CameraModel: projection equals OpenCV's, undistortion inverts it, bad matrices refused."""

import cv2
import numpy as np
import pytest

from vesselmotion.vision.camera import CameraModel

K = [[1500.0, 0, 963.2], [0, 1500.7, 537.4], [0, 0, 1]]


@pytest.mark.parametrize(
    "dist",
    [
        [0, 0, 0, 0],
        [-0.12, 0.05, 0.0004, -0.0003, 0.0],
        [-0.3, 0.1, 0.001, 0.002, 0.01, 0.02, -0.01, 0.03],
        [-0.1, 0.02, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 0.0, -0.001, 0.0],
    ],
)
def test_projection_matches_opencv_and_inverts(dist):
    cam = CameraModel(K, dist, (1920, 1080))
    rng = np.random.default_rng(7)
    P = rng.uniform([-1.0, -0.6, 2.0], [1.0, 0.6, 4.0], (200, 3))
    ours = cam.project(P)
    ref = cv2.projectPoints(P, np.zeros(3), np.zeros(3), np.array(K), np.array(dist, float))[0].reshape(-1, 2)
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    np.testing.assert_allclose(cam.normalized_from_pixels(ours), P[:, :2] / P[:, 2:], atol=1e-9)


def test_pose_projection_and_empty():
    cam = CameraModel(K, [0, 0, 0, 0, 0], (1920, 1080))
    # A point 3 m straight ahead of the camera lands on the principal point.
    assert cam.project_pose([[0, 0, 0]], np.eye(3), [0, 0, 3.0])[0] == pytest.approx([963.2, 537.4])
    assert cam.project(np.empty((0, 3))).shape == (0, 2)
    assert cam.normalized_from_pixels(np.empty((0, 2))).shape == (0, 2)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(camera_matrix=np.eye(2)), "shape (3, 3)"),
        (dict(camera_matrix=[[1500, 3, 960], [0, 1500, 540], [0, 0, 1]]), "zero skew"),
        (dict(camera_matrix=[[-1, 0, 960], [0, 1500, 540], [0, 0, 1]]), "fx, fy > 0"),
        (dict(dist_coeffs=[0.1, 0.2, 0.3]), "4, 5, 8, 12 or 14"),
        (dict(image_size_wh=(0, 1080)), "positive"),
    ],
)
def test_bad_cameras_are_refused_with_reason(kwargs, words):
    args = dict(camera_matrix=K, dist_coeffs=[0, 0, 0, 0, 0], image_size_wh=(1920, 1080)) | kwargs
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
        CameraModel(**args)
