"""The area-coverage rasteriser against exact areas computed independently here.

Truth: the area of (pixel square ∩ polygon) by clipping the square with each half-plane of
a convex polygon (Sutherland-Hodgman) and the shoelace formula — a different algorithm
from the rasteriser's signed-area accumulation.
"""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from vesselmotion.synth.raster import edge_coverage, paint_polygons


def _clip(poly, a, b):
    """Part of polygon (list of (x, y)) left of the directed line a->b (y down: left = inside of a CW ring)."""
    out = []
    side = [(b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) for p in poly]
    for i, p in enumerate(poly):
        q, sp, sq = poly[(i + 1) % len(poly)], side[i], side[(i + 1) % len(poly)]
        if sp >= 0:
            out.append(p)
        if (sp >= 0) != (sq >= 0):
            t = sp / (sp - sq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _area(poly):
    if len(poly) < 3:
        return 0.0
    x = np.array([p[0] for p in poly])
    y = np.array([p[1] for p in poly])
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def _exact_coverage(convex_ring, w, h):
    """(h, w) covered fractions of a convex ring (any orientation) by clipping every pixel square."""
    ring = [tuple(p) for p in np.asarray(convex_ring, dtype=float)]
    x = np.array([p[0] for p in ring])
    y = np.array([p[1] for p in ring])
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        ring = ring[::-1]  # make "left of each edge" the inside
    out = np.zeros((h, w))
    for r in range(h):
        for c in range(w):
            sq = [(c - 0.5, r - 0.5), (c + 0.5, r - 0.5), (c + 0.5, r + 0.5), (c - 0.5, r + 0.5)]
            for i in range(len(ring)):
                sq = _clip(sq, ring[i], ring[(i + 1) % len(ring)])
                if not sq:
                    break
            out[r, c] = _area(sq)
    return out


def _paint(rings, colours, w, h, background=0.0, channels=1):
    img = np.full((h, w, channels), background, dtype=np.float64)
    paint_polygons(img, rings, colours)
    return img


@pytest.mark.parametrize("x_edge", [10.0, 10.3, 10.5, 10.77, 11.4999])
def test_vertical_half_plane_gives_the_covered_fraction(x_edge):
    ring = np.array([[x_edge, -5.0], [100.0, -5.0], [100.0, 50.0], [x_edge, 50.0]])
    img = _paint([ring], [[1.0]], 24, 8)[..., 0]
    cols = np.arange(24)
    expected = np.clip(cols + 0.5 - x_edge, 0.0, 1.0)
    np.testing.assert_allclose(img, np.broadcast_to(expected, img.shape), atol=1e-9)


@pytest.mark.parametrize("angle_deg,offset", [(17.0, 0.31), (63.0, -0.42), (-38.0, 0.07), (89.0, 0.5)])
def test_slanted_half_plane_matches_exact_clipping(angle_deg, offset):
    w, h = 16, 12
    a = np.radians(angle_deg)
    centre = np.array([7.3, 5.6]) + offset * np.array([-np.sin(a), np.cos(a)])
    d = np.array([np.cos(a), np.sin(a)])
    n = np.array([-d[1], d[0]])
    far = 200.0
    # A huge square on one side of the line through `centre` stands for the half-plane.
    ring = np.array([centre - far * d, centre + far * d, centre + far * d + far * n, centre - far * d + far * n])
    img = _paint([ring], [[1.0]], w, h)[..., 0]
    np.testing.assert_allclose(img, _exact_coverage(ring, w, h), atol=1e-9)
    assert img.min() >= -1e-12 and img.max() <= 1 + 1e-12


def test_small_rotated_square_total_equals_its_area_and_each_pixel_is_exact():
    side, a = 2.37, np.radians(23.0)
    u, v = side * np.array([np.cos(a), np.sin(a)]), side * np.array([-np.sin(a), np.cos(a)])
    p0 = np.array([5.21, 3.64])
    ring = np.array([p0, p0 + u, p0 + u + v, p0 + v])
    img = _paint([ring], [[1.0]], 12, 10)[..., 0]
    assert img.sum() == pytest.approx(side**2, abs=1e-9)
    np.testing.assert_allclose(img, _exact_coverage(ring, 12, 10), atol=1e-9)


def test_random_triangles_match_exact_clipping_in_both_orientations():
    rng = np.random.default_rng(7)
    for _ in range(6):
        tri = rng.uniform([-3, -3], [17, 13], (3, 2))
        if _area([tuple(p) for p in tri]) < 0.5:
            continue
        truth = _exact_coverage(tri, 14, 10)
        for ring in (tri, tri[::-1]):
            np.testing.assert_allclose(_paint([ring], [[1.0]], 14, 10)[..., 0], truth, atol=1e-9)


def test_polygon_crossing_every_border_is_clipped_exactly():
    ring = np.array([[-6.3, 4.2], [5.1, -7.7], [19.6, 3.9], [8.2, 15.8]])  # beyond all 4 sides of 12x9
    img = _paint([ring], [[1.0]], 12, 9)[..., 0]
    np.testing.assert_allclose(img, _exact_coverage(ring, 12, 9), atol=1e-9)


def test_faces_sharing_an_edge_mix_by_area_without_background_leak():
    # Two quads sharing the slanted edge (4.3, -1) -> (7.8, 9): together they cover the image.
    left = np.array([[-1.0, -1.0], [4.3, -1.0], [7.8, 9.0], [-1.0, 9.0]])
    right = np.array([[4.3, -1.0], [13.0, -1.0], [13.0, 9.0], [7.8, 9.0]])
    img = _paint([left, right], [[100.0, 1.0], [20.0, 1.0]], 12, 8, background=-50.0, channels=2)
    np.testing.assert_allclose(img[..., 1], 1.0, atol=1e-9)  # alpha sums to 1: no background
    a_left = _exact_coverage(left, 12, 8)
    np.testing.assert_allclose(img[..., 0], 100.0 * a_left + 20.0 * (1 - a_left), atol=1e-7)


def test_paint_over_background_is_the_area_weighted_mix():
    ring = np.array([[2.25, 1.6], [7.9, 2.2], [6.4, 6.75]])
    img = _paint([ring], [[200.0, 50.0, 10.0]], 10, 8, background=30.0, channels=3)
    a = _exact_coverage(ring, 10, 8)[..., None]
    np.testing.assert_allclose(img, 30.0 * (1 - a) + np.array([200.0, 50.0, 10.0]) * a, atol=1e-7)


def test_nothing_to_paint_leaves_the_image_unchanged():
    img = _paint([], np.empty((0, 1)), 6, 4, background=3.0)
    assert np.all(img == 3.0)
    degenerate = [np.array([[1.0, 1.0], [3.0, 2.0]])]  # two vertices: no area
    assert np.all(_paint(degenerate, [[9.0]], 6, 4, background=3.0) == 3.0)
    outside = [np.array([[20.0, 1.0], [25.0, 1.0], [25.0, 3.0]])]
    assert np.all(_paint(outside, [[9.0]], 6, 4, background=3.0) == 3.0)
    cells = edge_coverage([], np.empty((0, 2)), (6, 4))
    assert cells.rows.shape == (0,) and cells.values.shape == (0, 2)


def test_polygons_just_beyond_the_borders_leave_the_image_unchanged():
    # Wholly right of the last column in some rows (a scan-line fill clamps such spans onto
    # the border), and one ending exactly on the top edge of row 0.
    beyond_right = np.array([[11.64, 7.668], [14.664, 4.635], [15.267, 6.378], [14.549, 7.750]])
    on_top_edge = np.array([[5.5, -1.5], [7.5, -1.0], [6.5, -0.5], [6.0, -0.5]])
    for ring in (beyond_right, on_top_edge):
        img = _paint([ring], [[1.0]], 13, 11)[..., 0]
        np.testing.assert_allclose(img, _exact_coverage(ring, 13, 11), atol=1e-9)


def test_random_convex_polygons_on_and_off_the_image_match_exact_clipping():
    rng = np.random.default_rng(11)
    for k in range(40):
        n = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        ring = rng.uniform(-6, 18, 2) + rng.uniform(0.3, 12) * np.column_stack([np.cos(ang), np.sin(ang)])
        if k % 2:
            ring = np.round(ring * 2) / 2  # vertices on pixel centres and pixel edges
        if _area([tuple(p) for p in ring]) < 1e-3:
            continue
        ring = ring[ConvexHull(ring).vertices]  # rounding may have dented it
        img = _paint([ring], [[1.0]], 13, 11)[..., 0]
        np.testing.assert_allclose(img, _exact_coverage(ring, 13, 11), atol=1e-9)
