"""Rendered ArUco markers: the bodies draw exactly OpenCV's bit pattern, and OpenCV reads them."""

import cv2
import numpy as np
import pytest

from vesselmotion.synth.markers import _black_rectangles, marker_bits, marker_bodies, marker_target
from vesselmotion.synth.presets import marker_scene
from vesselmotion.synth.render import FrameRenderer


@pytest.mark.parametrize("dictionary, marker_id", [("DICT_4X4_50", 0), ("DICT_4X4_50", 7),
                                                  ("DICT_6X6_250", 33), ("DICT_APRILTAG_36h11", 5)])
def test_black_rectangles_tile_the_black_cells_exactly_once(dictionary, marker_id):
    bits = marker_bits(dictionary, marker_id)
    # Independent truth: OpenCV's own rendering of the marker, one pixel per cell.
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    assert (bits == (d.generateImageMarker(marker_id, d.markerSize + 2) < 128)).all()
    cover = np.zeros(bits.shape, int)
    for r0, c0, r1, c1 in _black_rectangles(bits):
        cover[r0:r1, c0:c1] += 1
    assert (cover == bits).all()


def test_unknown_dictionary_is_refused_by_name():
    with pytest.raises(ValueError, match="DICT_5X5_9"):
        marker_bits("DICT_5X5_9", 1)


def test_the_black_square_corners_are_the_target_points():
    t = marker_target("m", "DICT_4X4_50", 3, 0.08, (0.1, 0.2, 0.3), (90.0, 0.0, 30.0))
    bodies = marker_bodies(t)
    black = np.concatenate([b.vertices_m for b in bodies[1:]])
    # Each corner of the square is a vertex of a black slab's top face.
    for name, p in t.points_m.items():
        assert np.min(np.linalg.norm(black - p, axis=1)) < 1e-12, name
    # Corners 0..3 go clockwise seen from the front (+z of the marker): OpenCV's order.
    P = np.array([t.points_m[str(k)] for k in range(4)])
    normal = np.cross(P[1] - P[0], P[2] - P[1])
    front = marker_bodies(t)[0].normals[1]  # the plate's +z face
    assert normal @ front < 0


def test_opencv_finds_every_rendered_marker_near_its_true_corners():
    scene = marker_scene((1280, 720))
    r = FrameRenderer(scene)
    img = cv2.cvtColor(r.finish(r.render(np.eye(4), 0.0), 0), cv2.COLOR_RGB2GRAY)
    truth = r.truth(np.eye(4))
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = det.detectMarkers(img)
    assert sorted(ids.ravel().tolist()) == [1, 2, 3]
    for c, i in zip(corners, ids.ravel()):
        name = next(t.name for t in scene.vessel.targets if t.marker_id == int(i))
        true = np.array([truth.xy_px[k] for k, (tn, pn) in enumerate(zip(truth.targets, truth.points))
                         if tn == name])
        # OpenCV's contour corners are pixel-level: within ~1.5 px of the truth.
        assert np.max(np.linalg.norm(c.reshape(4, 2) - true, axis=1)) < 1.5
