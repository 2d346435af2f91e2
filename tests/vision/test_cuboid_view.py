"""What of a cuboid a camera sees: visible faces, and the edges of faces seen nearly edge-on."""

import numpy as np
import pytest

from vesselmotion.synth.presets import look_at
from vesselmotion.targets import Target, cuboid_corners
from vesselmotion.vision.cuboid import target_view

# A 1 m cube standing on the origin: its top face is the plane z = 1.
CUBE = Target("c", "cuboid", cuboid_corners(np.ones(3), np.zeros(3), np.zeros(3)), size_m=np.ones(3),
              position_m=np.zeros(3), rpy_deg=np.zeros(3))
TOP_FAR = {frozenset(("+x+y+z", "-x+y+z")), frozenset(("-x+y+z", "-x-y+z"))}


def _view(eye_height_m):
    # Seen from the +x, -y quarter, ~5.2 m from the top face's centre.
    T = look_at((5.0, -1.5, eye_height_m), (0.0, 0.0, 1.0))
    return target_view(CUBE, T[:3, :3], T[:3, 3])


def test_a_top_face_seen_nearly_edge_on_is_not_measured_but_its_far_edges_crowd_the_view():
    # Eye 0.3 m above the top face: it turns towards the camera by cos ~0.3 / 5.2 = 0.06,
    # under the 0.12 a measured face needs.
    view = _view(1.3)
    assert set(view.faces) == {"+x", "-y"}
    # The top face's two edges it shares with the visible sides are measured (the sides'
    # top edges); its other two, the sliver's far edges, are only in the image.
    assert set(map(frozenset, view.crowding)) == TOP_FAR
    assert not TOP_FAR & set(map(frozenset, view.edges))


@pytest.mark.parametrize("eye_height_m", [3.0, 0.7])
def test_no_crowding_when_the_top_face_is_plainly_seen_or_turned_away(eye_height_m):
    view = _view(eye_height_m)
    assert ("+z" in view.faces) == (eye_height_m > 1.0)
    assert view.crowding == ()


def test_a_planner_kept_across_frames_follows_the_faces_as_they_come_into_view():
    # The views a planner re-uses must be the ones of the current pose: eyes from above
    # the top face, at its height, and below it (top face seen, a sliver, turned away),
    # then back up, through one planner; each as a fresh target_view gives it.
    from vesselmotion.vision.cuboid import ViewPlanner

    planner = ViewPlanner(CUBE)
    for height, top in ((3.0, "seen"), (1.3, "sliver"), (0.7, "away"), (3.0, "seen"), (1.3, "sliver")):
        T = look_at((5.0, -1.5, height), (0.0, 0.0, 1.0))
        got = planner.view(T[:3, :3], T[:3, 3])
        assert got == _view(height)
        assert ("+z" in got.faces) == (top == "seen")
        assert bool(got.crowding) == (top == "sliver")
    # Seen from the -x, +y quarter instead, the other two sides are the visible ones.
    T = look_at((-5.0, 1.5, 3.0), (0.0, 0.0, 1.0))
    assert set(planner.view(T[:3, :3], T[:3, 3]).faces) == {"-x", "+y", "+z"}
