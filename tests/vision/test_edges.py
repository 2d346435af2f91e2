"""Sub-pixel edge lines and corners against analytically known truth.

The test images are rendered here independently of the product's renderer: each pixel is
the fraction of its 16x16 sub-samples that fall inside a polygon defined in *undistorted
normalised* coordinates, each sub-sample being undistorted with OpenCV. The edges are
therefore exactly straight in the undistorted image and curved in the raw one.
"""

import cv2
import numpy as np
import pytest

from vesselmotion.vision.camera import CameraModel
from vesselmotion.vision.edges import EdgeSearch, intersect_line_sets, intersect_lines, measure_edges

SS = 16


def _render_polygon(camera: CameraModel, poly_norm: np.ndarray, fg=200.0, bg=50.0) -> np.ndarray:
    """Area-coverage render of a convex polygon (either orientation), normalised coordinates (N, 2)."""
    w, h = camera.image_size_wh
    s = (np.arange(SS) + 0.5) / SS - 0.5
    xs = (np.arange(w)[:, None] + s[None, :]).reshape(-1)
    ys = (np.arange(h)[:, None] + s[None, :]).reshape(-1)
    X, Y = np.meshgrid(xs, ys)
    n = camera.normalized_from_pixels(np.column_stack([X.ravel(), Y.ravel()]))
    inside = np.ones(len(n), dtype=bool)
    m = len(poly_norm)
    x, y = poly_norm[:, 0], poly_norm[:, 1]
    orient = np.sign(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    for i in range(m):
        a, b = poly_norm[i], poly_norm[(i + 1) % m]
        e = b - a
        inside &= orient * (e[0] * (n[:, 1] - a[1]) - e[1] * (n[:, 0] - a[0])) >= 0
    cov = inside.reshape(h, SS, w, SS).mean(axis=(1, 3))
    return bg + (fg - bg) * cov


def _camera(dist):
    return CameraModel([[400.0, 0, 79.5], [0, 400.0, 59.5], [0, 0, 1]], dist, (160, 120))


def _segment_cam(a_norm, b_norm, z=2.0):
    return np.array([[a_norm[0] * z, a_norm[1] * z, z], [b_norm[0] * z, b_norm[1] * z, z]])


@pytest.mark.parametrize("dist", [[0, 0, 0, 0, 0], [-0.25, 0.1, 0.001, -0.001, 0]])
def test_polygon_edges_recovered_to_hundredths_of_a_pixel(dist):
    cam = _camera(dist)
    # A quadrilateral, counter-clockwise in image axes (y down), edges 40-70 px long.
    poly = np.array([[-0.12, -0.08], [-0.09, 0.09], [0.11, 0.07], [0.10, -0.10]])
    # Optics always blur a little (sigma 0.7 px as on the synthetic clips); a perfectly sharp
    # edge gives a 1-px ramp, on which the log-parabola peak is biased by ~0.02 px.
    img = cv2.GaussianBlur(_render_polygon(cam, poly).astype(np.float32), (0, 0), 0.7)
    ends = np.array([_segment_cam(poly[i], poly[(i + 1) % 4]) for i in range(4)])
    # Predict the edges 1.5 px off, as a tracker's prediction would be.
    lines = measure_edges(img, cam, ends + [0.003, -0.002, 0.0], EdgeSearch(radius_px=4.0), None)
    K = cam.camera_matrix
    for i, ln in enumerate(lines):
        assert ln is not None
        for p in (poly[i], poly[(i + 1) % 4]):
            xy = p * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
            assert abs(xy @ ln.normal - ln.offset) < 0.015
    corners = [intersect_lines([lines[i - 1], lines[i]]) for i in range(4)]
    for i, (xy, sigma) in enumerate(corners):
        truth = poly[i] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        assert np.linalg.norm(xy - truth) < 0.03
        assert 0 < sigma < 0.05


def test_noise_gives_honest_sigma():
    cam = _camera([0, 0, 0, 0, 0])
    poly = np.array([[-0.12, -0.08], [-0.09, 0.09], [0.11, 0.07], [0.10, -0.10]])
    clean = cv2.GaussianBlur(_render_polygon(cam, poly), (0, 0), 0.7)
    rng = np.random.default_rng(3)
    K = cam.camera_matrix
    ends = np.array([_segment_cam(poly[i], poly[(i + 1) % 4]) for i in range(4)])
    errs, sigmas = [], []
    for _ in range(30):
        img = (clean + rng.normal(0, 3.0, clean.shape)).astype(np.float32)
        lines = measure_edges(img, cam, ends, EdgeSearch(radius_px=3.0), None)
        xy, sigma = intersect_lines([lines[3], lines[0]])
        errs.append(xy - (poly[0] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]))
        sigmas.append(sigma)
    rms = float(np.sqrt(np.mean(np.sum(np.square(errs), axis=1) / 2)))
    # The reported sigma must be the right order of magnitude (within a factor of 2.5).
    assert 0.4 < np.mean(sigmas) / rms < 2.5


def test_polarity_rejects_the_wrong_edge():
    # Two parallel edges 3 px apart of opposite sign: the expected polarity picks the right one.
    cam = _camera([0, 0, 0, 0, 0])
    img = np.full((120, 160), 50.0, np.float32)
    img[:, 80:] = 200.0
    img[:, 83:] = 20.0
    z = 2.0
    x = (80 - 0.5 - 79.5) / 400.0
    ends = np.array([[[x * z, -0.1 * z, z], [x * z, 0.1 * z, z]]])
    down = measure_edges(img, cam, ends, EdgeSearch(radius_px=4.0), [-1.0])
    up = measure_edges(img, cam, ends, EdgeSearch(radius_px=4.0), [+1.0])
    # Edge positions in x: 79.5 (rising) and 82.5 (falling). Normals may point either way.
    for ln in (down[0], up[0]):
        assert abs(abs(ln.normal[0]) - 1) < 1e-6
    pos = {s: abs(ln.offset / ln.normal[0]) for s, ln in (("down", down[0]), ("up", up[0]))}
    assert sorted(pos.values()) == pytest.approx([79.5, 82.5], abs=0.05)
    assert pos["down"] != pytest.approx(pos["up"], abs=1.0)


def _render_optics_first(camera: CameraModel, layers, sigma_px: float) -> np.ndarray:
    """Polygons (normalised coordinates, each (poly, value), painted in order) rendered as a
    camera forms an image: the scene at 16 x 16 sub-pixels, blurred there by a Gaussian of
    ``sigma_px``, then integrated over each pixel (blurring the integrated pixels instead
    puts a pixel-phase error on every edge, which a model of two close steps picks up)."""
    w, h = camera.image_size_wh
    s = (np.arange(SS) + 0.5) / SS - 0.5
    X, Y = np.meshgrid((np.arange(w)[:, None] + s).reshape(-1), (np.arange(h)[:, None] + s).reshape(-1))
    n = camera.normalized_from_pixels(np.column_stack([X.ravel(), Y.ravel()]))
    fine = np.zeros(len(n), np.float32)
    for poly, value in layers:
        inside = np.ones(len(n), dtype=bool)
        x, y = poly[:, 0], poly[:, 1]
        orient = np.sign(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        for i in range(len(poly)):
            a, e = poly[i], poly[(i + 1) % len(poly)] - poly[i]
            inside &= orient * (e[0] * (n[:, 1] - a[1]) - e[1] * (n[:, 0] - a[0])) >= 0
        fine[inside] = value
    fine = cv2.GaussianBlur(fine.reshape(h * SS, w * SS), (0, 0), sigma_px * SS)
    return fine.reshape(h, SS, w, SS).mean(axis=(1, 3))


def _face_with_sliver(width_px: float, tilt: float = 0.0, sliver=140.0, sigma_px=0.7):
    """A face (200 on a 50 background) whose top edge has, along its left half, a sliver
    ``width_px`` wide of another face (``sliver``) beyond it: a face seen nearly edge-on,
    in the image but not measured. Returns the image, the top edge and the sliver's other
    edges (camera axes) and the top edge's true end points (px)."""
    cam = _camera([0, 0, 0, 0, 0])
    face = np.array([[-0.1, -0.05 - tilt], [0.1, -0.05 + tilt], [0.1, 0.1], [-0.1, 0.1]])
    dy = width_px / cam.camera_matrix[1, 1]
    strip = np.array([[-0.1, -0.05 - tilt - dy], [0.0, -0.05 - dy], [0.0, -0.05], [-0.1, -0.05 - tilt]])
    ground = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    img = _render_optics_first(cam, [(ground, 50.0), (face, 200.0), (strip, sliver)], sigma_px)
    top = np.array([_segment_cam(face[0], face[1])])
    crowding = np.array([_segment_cam(strip[0], strip[1]), _segment_cam(strip[1], strip[2])])
    K = cam.camera_matrix
    return cam, img, top, crowding, face[:2] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]


@pytest.mark.parametrize("width_px,tilt", [(2.0, 0.0), (2.5, 0.0), (3.5, 0.0), (3.0, 0.004), (4.0, 0.004)])
def test_an_edge_beside_a_sliver_is_measured_by_a_two_step_fit(width_px, tilt):
    """The sliver's far edge lies inside the top edge's centroid window: measured as if
    nothing were beside it, the edge is pulled 0.2-2.3 px. Kept clear of it (the sliver's
    edges given as crowding, the two-step fit off), the line rests on the right half alone;
    with the fit (the default), the crowded half is measured too, to a few thousandths of
    a pixel, at every pixel phase of the two steps."""
    cam, img, top, crowding, ends_px = _face_with_sliver(width_px, tilt)

    def end_errors(ln):
        return np.abs(ends_px @ ln.normal - ln.offset)

    pulled = measure_edges(img, cam, top, EdgeSearch(radius_px=4.0), None)[0]
    skipped = measure_edges(img, cam, top, EdgeSearch(radius_px=4.0, crowding_fit=False), None, crowding)[0]
    fitted = measure_edges(img, cam, top, EdgeSearch(radius_px=4.0), None, crowding)[0]
    assert end_errors(pulled).max() > 0.15
    assert end_errors(skipped).max() < 0.01
    assert skipped.n_points < 0.6 * pulled.n_points  # only the right half, 5 px and more from the sliver
    assert end_errors(fitted).max() < 0.01
    assert fitted.n_points >= 0.9 * pulled.n_points


def test_beside_a_sliver_the_two_step_fit_is_unbiased_under_noise():
    """With sensor noise (2 DN) the points of the two-step fit scatter more than centroids
    (six parameters from a strip of pixels), but do not shift: over 12 noisy images the
    line's signed error at the crowded end averages to a few thousandths of a pixel, and a
    single image's stays within a few hundredths."""
    cam, img, top, crowding, ends_px = _face_with_sliver(3.0, 0.004)
    rng = np.random.default_rng(5)
    signed = []
    for _ in range(12):
        noisy = (img + rng.normal(0, 2.0, img.shape)).astype(np.float32)
        ln = measure_edges(noisy, cam, top, EdgeSearch(radius_px=4.0), None, crowding)[0]
        signed.append(float(ends_px[0] @ ln.normal - ln.offset))  # the left end: the sliver's
    assert abs(np.mean(signed)) < 0.01
    assert np.abs(signed).max() < 0.06


def test_empty_and_degenerate_inputs():
    cam = _camera([0, 0, 0, 0, 0])
    img = np.zeros((120, 160), np.float32)
    assert measure_edges(img, cam, np.empty((0, 2, 3)), EdgeSearch(), None) == []
    # A flat image has no edge: no line.
    ends = np.array([_segment_cam([-0.1, 0], [0.1, 0])])
    assert measure_edges(img, cam, ends, EdgeSearch(), None) == [None]
    assert intersect_lines([]) is None


def test_vectorised_intersection_matches_scalar():
    rng = np.random.default_rng(0)
    ang = rng.uniform(0, np.pi, 6)
    normal = np.column_stack([np.cos(ang), np.sin(ang)])
    offset = rng.uniform(-50, 50, 6)
    sigma = rng.uniform(0.01, 0.1, 6)
    sets = np.array([[0, 1, -1], [2, 3, 4], [5, -1, -1]])
    xy, sig, ok = intersect_line_sets(normal, offset, sigma, sets)
    from vesselmotion.vision.edges import EdgeLine

    L = [EdgeLine(normal[i], offset[i], sigma[i], 10, 1.0, 1.0) for i in range(6)]
    for c, s in enumerate(sets):
        ref = intersect_lines([L[i] for i in s if i >= 0])
        assert ok[c] == (ref is not None)
        if ref is not None:
            assert np.allclose(xy[c], ref[0]) and sig[c] == pytest.approx(ref[1])


def test_a_long_edge_is_sampled_sparsely_and_its_span_is_its_length():
    """At most ``max_samples`` samples along an edge, spread over all of it; the line's
    ``span_px`` is the length its points cover whatever their spacing."""
    cam = _camera([0, 0, 0, 0, 0])
    K = cam.camera_matrix
    # A long quadrilateral (top edge ~120 px) and a sampling cap below its length.
    poly = np.array([[-0.17, -0.05], [-0.17, 0.05], [0.15, 0.06], [0.15, -0.06]])
    img = cv2.GaussianBlur(_render_polygon(cam, poly).astype(np.float32), (0, 0), 0.7)
    ends = np.array([_segment_cam(poly[i], poly[(i + 1) % 4]) for i in range(4)])
    dense = measure_edges(img, cam, ends, EdgeSearch(radius_px=4.0, spacing_px=1.0, max_samples=10_000), None)
    sparse = measure_edges(img, cam, ends, EdgeSearch(radius_px=4.0, spacing_px=1.0, max_samples=30), None)
    for i, (d, s) in enumerate(zip(dense, sparse)):
        a, b = (p * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]] for p in (poly[i], poly[(i + 1) % 4]))
        length = float(np.linalg.norm(b - a))
        assert s.n_points <= 30
        if length > 40:
            assert d.n_points > 30
        # Both cover the edge less its trimmed ends (2.5 px each side).
        for ln in (d, s):
            assert abs(ln.span_px - (length - 5.0)) < max(3.0, (length - 5.0) / max(ln.n_points - 1, 1) + 1.0)
            for p in (a, b):
                assert abs(p @ ln.normal - ln.offset) < 0.03


def _px_to_norm(cam: CameraModel, xy_px) -> np.ndarray:
    K = cam.camera_matrix
    return (np.asarray(xy_px, dtype=float) - [K[0, 2], K[1, 2]]) / [K[0, 0], K[1, 1]]


def test_a_weak_edge_at_an_acute_corner_is_not_captured_by_the_bright_face_beside_it():
    # A cube's side face seen obliquely: dark (76) against the floor (90), so its outer edge
    # C-D is weak (14 grey levels), and at corner C it meets, 40 deg away, the edge of the
    # bright top face (180). Within ~5 px of C the weak edge's profiles also cross the bright
    # edge, 7 times stronger: taking that peak bent the measured line by 2.5 px at C.
    cam = _camera([0, 0, 0, 0, 0])
    C, D, E, F, G, H = (60, 30), (60, 95), (85, 105), (85, 60), (110, 35), (70, 5)
    dark = _render_polygon(cam, _px_to_norm(cam, [C, D, E, F]), fg=76.0, bg=0.0)
    top = _render_polygon(cam, _px_to_norm(cam, [C, F, G, H]), fg=180.0, bg=0.0)
    floor = 90.0 * (1 - dark / 76.0 - top / 180.0)
    img = cv2.GaussianBlur((floor + dark + top).astype(np.float32), (0, 0), 0.7)
    seg = [_segment_cam(*_px_to_norm(cam, [a, b])) for a, b in ((C, D), (C, F), (C, H))]
    lines = measure_edges(img, cam, np.array(seg), EdgeSearch(radius_px=4.0), None)
    weak = lines[0]
    assert weak is not None
    for p in (C, D):  # the true ends lie on the measured line
        assert abs(weak.normal @ np.asarray(p, float) - weak.offset) < 0.03


def test_corner_trims_grow_at_acute_corners_only():
    from vesselmotion.vision.edges import corner_trims

    cam = _camera([0, 0, 0, 0, 0])
    O, A, B, R = (80, 60), (80, 110), (80 + 50 * np.sin(np.radians(30)), 60 + 50 * np.cos(np.radians(30))), (130, 60)
    seg = np.array([_segment_cam(*_px_to_norm(cam, [O, p])) for p in (A, B, R)])
    def px(ends):
        return cam.project(ends.reshape(-1, 3)).reshape(-1, 2, 2)

    t = corner_trims(seg, px(seg), 2.5, 3.0)
    # O-A and O-B meet at 30 deg: 3 / tan 30 = 5.2 px; O-R is 60 deg from O-B, 90 from O-A.
    assert t[0, 0] == pytest.approx(3.0 / np.tan(np.radians(30)), rel=1e-3)
    assert t[1, 0] == pytest.approx(3.0 / np.tan(np.radians(30)), rel=1e-3)
    assert t[2, 0] == pytest.approx(max(2.5, 3.0 / np.tan(np.radians(60))), rel=1e-3)
    assert np.allclose(t[:, 1], 2.5)  # the far ends meet nothing
    # A short edge keeps at least keep_px to be measured on.
    short = np.array([_segment_cam(*_px_to_norm(cam, [O, (80, 72)])), seg[1]])
    ts = corner_trims(short, px(short), 2.5, 3.0, keep_px=6.0)
    assert 12 - ts[0].sum() == pytest.approx(6.0, abs=1e-6)
    assert np.allclose(corner_trims(seg, px(seg), 2.5, 0.0), 2.5)  # clearance 0: the plain trim


def _wedge_corner(a_len_px: float):
    """Two side faces (100 and 92 DN) meeting on edge P-Q (``a_len_px`` long, weak: 8 DN),
    against a floor (80); at Q the narrower face's silhouette Q-T leaves A at 32 deg, as on
    the static bench's cube pitched by 45 deg. Exact area coverage, blur 0.7 px."""
    cam = _camera([0, 0, 0, 0, 0])
    Q = np.array([60.0, 57.0])
    P = Q - [0.0, a_len_px]
    T = Q + 40 * np.array([np.sin(np.radians(32)), -np.cos(np.radians(32))])
    R, S = np.array([30.0, 67.0]), P + [-30.0, 5.0]
    f1 = _render_polygon(cam, _px_to_norm(cam, [S, P, Q, R]), fg=1.0, bg=0.0)
    f2 = _render_polygon(cam, _px_to_norm(cam, [P, Q, T]), fg=1.0, bg=0.0)
    img = cv2.GaussianBlur((80.0 * (1 - f1 - f2) + 100.0 * f1 + 92.0 * f2).astype(np.float32), (0, 0), 0.7)
    pairs = [(P, Q), (Q, T), (Q, R), (P, T), (S, P)]
    return cam, img, pairs, np.array([_segment_cam(*_px_to_norm(cam, [a, b])) for a, b in pairs])


def test_near_an_acute_corner_the_centroid_window_is_narrowed_clear_of_the_other_edge():
    """A 17 px edge cannot afford the 4.8 px trim (3 px / tan 32 deg) at its acute corner and
    keep 12 px to fit, so samples stay where the silhouette crosses their profiles 1.6-4.4 px
    away. With the full +-3 px window that step pulls them (the line's end 1.4 px off); with
    the window narrowed to end 2 px short of the silhouette the line is within 0.1 px, and
    the lines of the longer edges at that corner improve too."""
    cam, img, pairs, seg = _wedge_corner(17.0)
    full = measure_edges(img, cam, seg, EdgeSearch(radius_px=4.0, corner_gap_px=0.0), None)
    narrowed = measure_edges(img, cam, seg, EdgeSearch(radius_px=4.0), None)

    def end_errors(ln, pair):
        return [abs(ln.normal @ p - ln.offset) for p in pair]

    assert max(end_errors(full[0], pairs[0])) > 0.5
    assert max(end_errors(narrowed[0], pairs[0])) < 0.1
    # 9 samples 2.5-14.5 px from P; the two within 4.8 px of Q (the silhouette < 3 px away
    # along the profile: no room for a 1 px window) are skipped.
    assert narrowed[0].n_points == 7
    for ln_full, ln, pair in zip(full[1:], narrowed[1:], pairs[1:]):
        assert max(end_errors(ln, pair)) <= max(end_errors(ln_full, pair)) + 1e-3
        assert max(end_errors(ln, pair)) < 0.07


def test_an_edge_that_loses_samples_to_an_acute_corner_is_fitted_from_fewer():
    """14 and 15 px long: 7 samples, 2 of them where the two edges' blurred steps merge (no
    room for a 1 px window). They are skipped, and the edge, left with 5, is still measured
    (a small target's scale rests on its short edges): within 0.12 px at both ends, where the
    full window left it 1.3-1.6 px off at the corner."""
    for length in (14.0, 15.0):
        cam, img, pairs, seg = _wedge_corner(length)
        full = measure_edges(img, cam, seg, EdgeSearch(radius_px=4.0, corner_gap_px=0.0), None)[0]
        ln = measure_edges(img, cam, seg, EdgeSearch(radius_px=4.0), None)[0]
        assert ln is not None and ln.n_points == 5
        assert max(abs(ln.normal @ p - ln.offset) for p in pairs[0]) < 0.12
        assert max(abs(full.normal @ p - full.offset) for p in pairs[0]) > 1.0
