"""Which side of each visible edge the background lies on (for a background plate), against
the cube's own silhouette: the convex hull of its projected corners."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vesselmotion.synth.presets import look_at
from vesselmotion.targets import Target, cuboid_corners
from vesselmotion.vision.camera import CameraModel
from vesselmotion.vision.target_measure import CuboidMeasurer

CUBE = Target("c", "cuboid", cuboid_corners(np.ones(3), np.zeros(3), np.zeros(3)), size_m=np.ones(3),
              position_m=np.zeros(3), rpy_deg=np.zeros(3))
CAM = CameraModel(np.array([[900.0, 0, 640], [0, 900.0, 360], [0, 0, 1]]), np.zeros(5), (1280, 720))


@pytest.mark.parametrize("eye", [(5.0, -1.5, 3.0), (-4.0, -3.0, 2.5), (-2.0, 5.0, 4.0)])
def test_silhouettes_face_the_background_and_inner_edges_have_the_cube_on_both_sides(eye):
    T = look_at(eye, (0.0, 0.0, 0.5))
    m = CuboidMeasurer(CUBE, CAM)
    view = m.plan(T)[0]
    sides = m.background_sides(T, view)
    P = CUBE.points_m
    R, t = T[:3, :3], T[:3, 3]
    corners = CAM.project(np.array([R @ p + t for p in P.values()]))
    hull = cv2.convexHull(corners.astype(np.float32))
    assert len(view.faces) == 3 and set(np.unique(sides)) == {-1.0, 0.0, 1.0}
    assert int(np.sum(sides == 0)) == 3  # the three edges meeting at the nearest corner
    for (a, b), side in zip(view.edges, sides):
        ab = CAM.project(np.array([R @ P[a] + t, R @ P[b] + t]))
        d = (ab[1] - ab[0]) / np.linalg.norm(ab[1] - ab[0])
        normal = np.array([-d[1], d[0]])  # as edges.sample_segments orients a sample's normal
        mid = ab.mean(axis=0)
        inside = [cv2.pointPolygonTest(hull, tuple(map(float, mid + s * 3.0 * normal)), False) > 0 for s in (1, -1)]
        if side == 0:
            assert inside == [True, True]
        else:  # 3 px beyond the edge on its background side is off the cube, on the other side on it
            assert inside == ([False, True] if side > 0 else [True, False])


def test_an_edge_beside_a_face_seen_nearly_edge_on_has_the_cube_on_both_sides():
    # From here the +x face is a sliver (turned towards the camera, too little to be measured):
    # beyond the edges it shares with the measured faces lies the sliver, not the background.
    T = look_at((1.0, 5.0, 4.0), (0.0, 0.0, 0.5))
    m = CuboidMeasurer(CUBE, CAM)
    view = m.plan(T)[0]
    assert set(view.faces) == {"+y", "+z"}
    sides = dict(zip(view.edges, m.background_sides(T, view)))
    assert sides[("+x+y+z", "+x+y-z")] == 0 and sides[("+x+y+z", "+x-y+z")] == 0
    assert sides[("+x+y-z", "-x+y-z")] != 0  # the +y face's bottom edge: the floor beyond
