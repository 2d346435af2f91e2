"""Rendered images against geometry: edge positions, truth points, faces, noise."""

import dataclasses

import cv2
import numpy as np
import pytest

from vesselmotion.synth.motions import T_earth_from_vessel, random_motion
from vesselmotion.synth.presets import default_scene, single_cube_scene
from vesselmotion.synth.render import FrameRenderer, RenderOptions
from vesselmotion.synth.scene import Body, Surface, prism_body
from vesselmotion.synth.truth import truth_points
from vesselmotion.targets import CUBOID_FACES

CLEAN = RenderOptions(noise_sigma_dn=0.0, shot_noise_gain=0.0, blur_sigma_px=0.0, glints=False)
# A cube off to the side (where the lens distortion moves points by 1-2.5 px), tilted.
OFF_CENTRE_POSE = np.array([0.25, 0.10, 0.0, 5.0, -3.0, 20.0])


@pytest.fixture(scope="module")
def cube_on_plain_floor():
    scene = single_cube_scene((640, 360), distance_m=1.0)
    floor = Surface(level_m=-0.04, base_rgb=(20.0, 20.0, 20.0), texture_amplitude=0.0, sky_rgb=None, glint_count=0)
    scene = dataclasses.replace(scene, surface=floor)
    renderer = FrameRenderer(scene, CLEAN)
    T = T_earth_from_vessel(OFF_CENTRE_POSE)[0]
    img = renderer.render(T, 0.0)
    return scene, T, img, renderer.finish(img.copy(), 0)


def _project(scene, T_ev, P_v):
    T = scene.T_cam_from_earth @ T_ev
    return scene.camera.project(np.asarray(P_v) @ T[:3, :3].T + T[:3, 3])


def _silhouette_edges_of_top(scene, T_ev):
    """Top-face edges (a, b) whose other face is turned away: the floor lies beyond them."""
    body = scene.bodies[0]
    eye_v = np.linalg.inv(scene.T_cam_from_earth @ T_ev)[:3, 3]
    facing = {k: body.normals[i] @ eye_v > body.offsets_m[i] for i, k in enumerate(CUBOID_FACES)}
    top = CUBOID_FACES["+z"][1]
    out = []
    for a, b in zip(top, top[1:] + top[:1]):
        other = next(k for k, (_, c) in CUBOID_FACES.items() if k != "+z" and a in c and b in c)
        if not facing[other]:
            out.append((a, b))
    return out


def _edge_errors(scene, T_ev, image, a, b, undistorted=False):
    """Per image column (or row) across the middle of edge a-b: area-based estimate - truth, px.

    Estimate: the face's covered length in a 9-pixel window across the edge is the sum of
    (I - floor) / (face - floor); the edge lies that far from the window's end.
    """
    pts = scene.vessel.targets[0].points_m
    s = np.linspace(0, 1, 4001)[:, None]
    edge3d = pts[a] + s * (pts[b] - pts[a])
    curve = _project(scene, T_ev, edge3d)
    if undistorted:
        T = scene.T_cam_from_earth @ T_ev
        Pc = edge3d @ T[:3, :3].T + T[:3, 3]
        cam = scene.camera
        curve_ref = Pc[:, :2] / Pc[:, 2:] * [cam.fx, cam.fy] + [cam.cx, cam.cy]
    else:
        curve_ref = curve
    top_centre = _project(scene, T_ev, [pts[c] for c in CUBOID_FACES["+z"][1]]).mean(axis=0)
    face_val = image[int(round(top_centre[1])), int(round(top_centre[0])), 1]
    floor_val = image[3, 3, 1]
    d = curve[-1] - curve[0]
    ax = 0 if abs(d[0]) > abs(d[1]) else 1  # step along the edge's major axis
    lo, hi = sorted((curve[0, ax], curve[-1, ax]))
    errs = []
    order = np.argsort(curve[:, ax])
    for q in range(int(np.ceil(lo + 0.2 * (hi - lo))), int(np.floor(hi - 0.2 * (hi - lo))) + 1):
        true = np.interp(q, curve[order, ax], curve[order, 1 - ax])
        ref = np.interp(q, curve_ref[np.argsort(curve_ref[:, ax]), ax], curve_ref[np.argsort(curve_ref[:, ax]), 1 - ax])
        r0, r1 = int(round(true)) - 4, int(round(true)) + 4
        line = image[r0:r1 + 1, q, 1] if ax == 0 else image[q, r0:r1 + 1, 1]
        covered = np.sum((line.astype(float) - floor_val) / (face_val - floor_val))
        est = r1 + 0.5 - covered if top_centre[1 - ax] > true else r0 - 0.5 + covered
        errs.append(est - ref)
    return np.array(errs)


def test_cube_edges_are_where_the_distorted_projection_puts_them(cube_on_plain_floor):
    scene, T, img, u8 = cube_on_plain_floor
    edges = _silhouette_edges_of_top(scene, T)
    assert len(edges) == 2
    for a, b in edges:
        err_float = _edge_errors(scene, T, img, a, b)
        err_u8 = _edge_errors(scene, T, u8, a, b)
        assert err_float.size >= 10
        assert np.max(np.abs(err_float)) < 1e-4
        assert np.max(np.abs(err_u8)) < 0.02
        # The test can tell: a projection without distortion misses by over 10x the tolerance.
        assert np.min(np.abs(_edge_errors(scene, T, img, a, b, undistorted=True))) > 0.2


def test_truth_points_are_the_camera_projection_of_the_pose(cube_on_plain_floor):
    scene, T, _, _ = cube_on_plain_floor
    truth = truth_points(scene, T)
    P = scene.vessel.targets[0].points_array(truth.points)
    T_cv = scene.T_cam_from_earth @ T
    rvec, _ = cv2.Rodrigues(T_cv[:3, :3])
    expected, _ = cv2.projectPoints(P, rvec, T_cv[:3, 3], scene.camera.camera_matrix, scene.camera.dist_coeffs)
    np.testing.assert_allclose(truth.xy_px, expected.reshape(-1, 2), atol=1e-9)
    np.testing.assert_allclose(truth.xy_px, scene.camera.project_pose(P, T_cv[:3, :3], T_cv[:3, 3]), atol=1e-9)
    # Seen from above the +x/-y side after the tilt: only the corner under the far side hides.
    assert [p for p, v in zip(truth.points, truth.visible) if not v] == ["-x+y-z"]


def test_default_scene_shows_three_faces_of_each_cube_and_seven_corners():
    scene = default_scene()
    truth = truth_points(scene, np.eye(4))
    for cube in ("cube_fwd", "cube_aft"):
        hidden = [p for t, p, v in zip(truth.targets, truth.points, truth.visible) if t == cube and not v]
        assert hidden == ["-x+y-z"]
        xy = truth.xy_px[[t == cube for t in truth.targets]]
        width, height = np.ptp(xy, axis=0)
        assert 50 < width < 110 and 40 < height < 100  # an 80 mm cube ~3 m away at f ~1750 px
    assert truth.visible_count("bridge") >= 6


def test_every_cube_corner_stays_visible_and_in_view_through_a_clip():
    scene = default_scene()
    t = np.arange(0, 10, 0.2)
    for seed in (1, 2, 3):
        for T in T_earth_from_vessel(random_motion(seed).at(t)):
            truth = truth_points(scene, T)
            assert truth.visible_count("cube_fwd") == 7 and truth.visible_count("cube_aft") == 7
            assert truth.visible_count("bridge") >= 6


def test_cube_faces_have_distinct_brightness_against_the_deck():
    scene = default_scene((960, 540))
    renderer = FrameRenderer(scene, CLEAN)
    img = renderer.render(np.eye(4), 0.0)
    luma = img @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    pts = scene.vessel.target("cube_fwd").points_m
    centre = {k: _project(scene, np.eye(4), [pts[c] for c in corners]).mean(axis=0)
              for k, (_, corners) in CUBOID_FACES.items() if k in ("+z", "-y", "+x")}
    val = {k: float(luma[int(round(y)), int(round(x))]) for k, (x, y) in centre.items()}
    below = _project(scene, np.eye(4), [pts["+x-y-z"] + np.array([0.03, -0.06, 0.0])])[0]
    deck = float(luma[int(round(below[1])), int(round(below[0]))])
    assert val["+z"] > val["-y"] + 30 > val["+x"] + 60
    assert min(val.values()) > deck + 30


def test_noise_has_the_stated_read_and_shot_components():
    scene = single_cube_scene((320, 180))
    flat = np.full((180, 320, 3), 100.0, dtype=np.float32)
    for read, gain in ((2.0, 0.0), (0.0, 0.5), (1.5, 0.02)):
        r = FrameRenderer(scene, RenderOptions(noise_sigma_dn=read, shot_noise_gain=gain, blur_sigma_px=0.0))
        out = r.finish(flat.copy(), 0).astype(float)
        expected = np.sqrt(read**2 + gain * 100.0 + 1 / 12)  # + uniform quantisation
        assert np.std(out, axis=(0, 1)) == pytest.approx([expected] * 3, rel=0.03)
        assert np.mean(out) == pytest.approx(100.0, abs=0.05)


def test_frames_are_reproducible_and_noise_changes_per_frame():
    scene = single_cube_scene((320, 180))
    a = FrameRenderer(scene, RenderOptions(seed=4))
    b = FrameRenderer(scene, RenderOptions(seed=4))
    T = T_earth_from_vessel(OFF_CENTRE_POSE)[0]
    f0 = a.finish(a.render(T, 0.0), 0)
    assert np.array_equal(f0, b.finish(b.render(T, 0.0), 0))
    assert not np.array_equal(f0, a.finish(a.render(T, 0.0), 1))


def test_bodies_must_be_convex_with_outward_faces():
    good = prism_body("box", [(0, 0), (1, 0), (1, 1), (0, 1)], 2, (0.0, 1.0), ((0.5, 0.5, 0.5),) * 3)
    assert np.allclose(np.sort(good.normals @ np.array([0, 0, 1.0])), [-1, 0, 0, 0, 0, 1])
    inward = tuple(tuple(reversed(f)) for f in good.faces)
    with pytest.raises(ValueError, match="convex"):
        Body("inside-out", good.vertices_m, inward, (0.5, 0.5, 0.5))
    with pytest.raises(ValueError, match="convex"):
        prism_body("dent", [(0, 0), (1, 0), (0.3, 0.3), (0, 1)], 2, (0.0, 1.0), ((0.5, 0.5, 0.5),) * 3)


def _physical_profile(scene, T_ev, a, b, face_val, floor_val, sigma_px, image):
    """Worst |rendered - physical| (DN) over 9-pixel windows across the middle of edge a-b.

    The physical value of a pixel, computed here from scratch: the straight edge (the
    distorted projection's tangent at that column) blurred by a Gaussian of ``sigma_px``,
    then integrated over the pixel's square (32 x 32 sub-samples).
    """
    from math import erf, sqrt

    pts = scene.vessel.targets[0].points_m
    s = np.linspace(0.35, 0.65, 7)[:, None]
    curve = _project(scene, T_ev, pts[a] + s * (pts[b] - pts[a]))
    top_centre = _project(scene, T_ev, [pts[c] for c in CUBOID_FACES["+z"][1]]).mean(axis=0)
    sub = (np.arange(32) + 0.5) / 32 - 0.5
    Phi = np.vectorize(lambda z: 0.5 * (1 + erf(z / sqrt(2))))
    worst = 0.0
    for k in range(1, len(curve) - 1):
        p0, tangent = curve[k], curve[k + 1] - curve[k - 1]
        normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
        if normal @ (top_centre - p0) < 0:
            normal = -normal  # towards the face
        col, row = int(round(p0[0])), int(round(p0[1]))
        for r in range(row - 4, row + 5):
            for c in (col,):
                X, Y = np.meshgrid(c + sub, r + sub)
                d = (X - p0[0]) * normal[0] + (Y - p0[1]) * normal[1]
                frac = float(Phi(d / sigma_px).mean())
                want = floor_val + (face_val - floor_val) * frac
                worst = max(worst, abs(float(image[r, c, 1]) - want))
    return worst


def test_supersampling_renders_the_optics_blur_before_the_pixels_integrate():
    """A camera blurs, then integrates over each pixel. With supersample S the renderer
    does the same; with 1 it blurs the integrated pixels, which at the edges of the cube is
    off by several DN against the physical value. Without blur both are the exact coverage."""
    scene = single_cube_scene((640, 360), distance_m=1.0)
    floor = Surface(level_m=-0.04, base_rgb=(20.0, 20.0, 20.0), texture_amplitude=0.0, sky_rgb=None, glint_count=0)
    scene = dataclasses.replace(scene, surface=floor)
    T = T_earth_from_vessel(OFF_CENTRE_POSE)[0]

    def frame(S, blur):
        r = FrameRenderer(scene, dataclasses.replace(CLEAN, supersample=S, blur_sigma_px=blur))
        return r.finish(r.render(T, 0.0), 0)

    assert np.array_equal(frame(1, 0.0), frame(3, 0.0))
    sharp = frame(1, 0.0)
    pts = scene.vessel.targets[0].points_m
    top_centre = _project(scene, T, [pts[c] for c in CUBOID_FACES["+z"][1]]).mean(axis=0)
    face_val, floor_val = float(sharp[int(round(top_centre[1])), int(round(top_centre[0])), 1]), float(sharp[3, 3, 1])
    (a, b), _ = _silhouette_edges_of_top(scene, T)
    worst = {S: _physical_profile(scene, T, a, b, face_val, floor_val, 0.7, frame(S, 0.7)) for S in (1, 4)}
    assert worst[4] < 0.8  # 8-bit rounding (0.5 DN) and the 1/S sub-pixel box
    assert worst[1] > 2.0
    with pytest.raises(ValueError, match="supersample"):
        RenderOptions(supersample=0)
