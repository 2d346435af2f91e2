"""Targets that declare their edges (a hull's sheer line): what is seen, and tracking with them."""

import numpy as np
import pytest

from vesselmotion.synth.presets import hull_edges_target, look_at
from vesselmotion.targets import Target
from vesselmotion.vision.cuboid import target_view

SQUARE = {"a": [0, 0, 0], "b": [1, 0, 0], "c": [1, 1, 0], "d": [0, 1, 0]}


def test_declared_edges_without_faces_are_seen_when_in_front_of_the_camera():
    t = Target("deck", "points", SQUARE, line_edges=(("a", "b"), ("b", "c")))
    T = look_at((0.5, -3.0, 2.0), (0.5, 0.5, 0.0))
    view = target_view(t, T[:3, :3], T[:3, 3])
    assert set(map(frozenset, view.edges)) == {frozenset("ab"), frozenset("bc")}
    # Their shared point is a corner of two edges, the ends of one edge each.
    assert len(view.corner_edges["b"]) == 2 and len(view.corner_edges["a"]) == 1
    # Behind the camera: nothing.
    T_back = look_at((0.5, -3.0, 2.0), (0.5, -6.0, 4.0))
    assert target_view(t, T_back[:3, :3], T_back[:3, 3]).edges == ()


def test_declared_edges_with_faces_keep_only_the_declared_among_the_visible():
    # A box's mesh whose declared edges are one top edge and one hidden bottom edge.
    P = {f"{x}{y}{z}": [float(x), float(y), float(z)] for x in (0, 1) for y in (0, 1) for z in (0, 1)}
    faces = (("000", "100", "110", "010"), ("001", "011", "111", "101"), ("000", "001", "101", "100"),
             ("100", "101", "111", "110"), ("110", "111", "011", "010"), ("010", "011", "001", "000"))
    t = Target("box", "points", P, faces=faces, line_edges=(("001", "101"), ("010", "110")))
    T = look_at((0.5, -4.0, 3.0), (0.5, 0.5, 0.5))  # sees the top and the y = 0 side
    view = target_view(t, T[:3, :3], T[:3, 3])
    assert [frozenset(e) for e in view.edges] == [frozenset(("001", "101"))]


@pytest.mark.parametrize("edges, words", [
    ((("a", "z"),), "unknown"), ((("a", "a"),), "two different"), ((("a", "b"), ("b", "a")), "once"), ((), "empty"),
])
def test_bad_declared_edges_are_refused(edges, words):
    with pytest.raises(ValueError, match=words):
        Target("deck", "points", SQUARE, line_edges=edges)


def test_only_points_targets_declare_edges():
    from vesselmotion.targets import cuboid_corners
    with pytest.raises(ValueError, match="only a points target"):
        Target("c", "cuboid", cuboid_corners(np.ones(3), np.zeros(3), np.zeros(3)), size_m=np.ones(3),
               position_m=np.zeros(3), rpy_deg=np.zeros(3), line_edges=(("+x+y+z", "-x+y+z"),))


def test_the_default_scenes_hull_target_lies_on_its_hull():
    """The hull target's points are the rendered hull's vertices (the deck edge) or on its
    stem edge below them (independent of the target's construction: the scene's hull body)."""
    from vesselmotion.synth.presets import default_scene
    scene = default_scene()
    hull = next(b for b in scene.bodies if b.name == "hull")
    V = np.asarray(hull.vertices_m)
    t = hull_edges_target()
    assert scene.vessel.target("hull").line_edges == t.line_edges
    for name, p in t.points_m.items():
        # On a vertical hull edge: some vertex has the same (x, y), and z within the hull's sides.
        same_xy = V[np.all(np.abs(V[:, :2] - p[:2]) < 1e-12, axis=1)]
        assert len(same_xy) == 2 and same_xy[:, 2].min() < p[2] <= same_xy[:, 2].max() + 1e-12, name
    # The camera's (starboard) side, but for the stem's port edge (its outline).
    assert all(p[1] < 0 for n, p in t.points_m.items() if not n.startswith("stem_port"))
    assert {n for n, p in t.points_m.items() if p[0] == max(q[0] for q in t.points_m.values())} == {
        "stem_stbd", "stem_stbd_low", "stem_port", "stem_port_low"}
    assert t.points_m["stem_stbd_low"][2] > 0.03  # above the water the motions can bring up


def test_tracking_with_the_hull_edges_follows_the_truth(small_clip):
    """The tracker refines on the declared edges (no option needed): every frame measured,
    within the engine's accuracy of the truth, and the poses differ from those without it."""
    from dataclasses import replace

    from vesselmotion.formats.camera import read_camera
    from vesselmotion.formats.motions import read_motions
    from vesselmotion.formats.seed import read_seed
    from vesselmotion.formats.vessel import read_vessel
    from vesselmotion.ingest.pipeline import measure_source, series_from_records
    from vesselmotion.ingest.sources import open_source

    cam, vessel = read_camera(small_clip.camera), read_vessel(small_clip.vessel)
    assert vessel.target("hull").line_edges  # synth writes the declared edges into vessel.json
    truth = read_motions(small_clip.truth).motions
    out = {}
    on_deck = replace(vessel, targets=tuple(t for t in vessel.targets if t.name != "hull"))
    for label, v in (("with", vessel), ("without", on_deck)):
        seed = read_seed(small_clip.seed)
        seed = type(seed)(seed.frame, {k: p for k, p in seed.targets.items() if k in {t.name for t in v.targets}})
        with open_source(small_clip.video) as src:
            rec = measure_source(src, cam, v, seed)
        assert all(r.status == "ok" for r in rec)
        out[label] = series_from_records(rec).motions
        rmse = np.sqrt(np.mean((out[label] - truth) ** 2, axis=0))
        assert np.all(rmse[:3] < 3e-3) and np.all(rmse[3:] < 0.15), (label, rmse)  # half HD, 2 s
    assert np.abs(out["with"] - out["without"])[:, :3].max() > 1e-5
