"""Cube candidates in an image: face regions, sub-pixel face quadrilaterals, grouped faces.

The image-processing half of :mod:`.detect_cuboid` (which documents the whole algorithm):

1. grey region -> Gaussian smoothing -> gradient magnitude -> adaptive threshold on the
   gradient -> erosion -> 4-connected components of the low-gradient pixels; the face-like
   ones (area, convexity, quadrilateral shape) are kept;
2. the 4 sides of each component's simplified hull whose lines enclose it in the smallest
   quadrilateral are pushed out to the edges and measured to sub-pixel
   (:func:`~.edges.measure_edges`, after undistortion); corners are intersections of
   adjacent lines, and a corner is *observed* only when the image shows
   both of its edges right up to it (an occluder hides it otherwise);
3. faces sharing an edge are grouped into :class:`~.labelling.CubeCandidate` objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import cv2
import numpy as np

from .camera import CameraModel
from .edges import EdgeLine, EdgeSearch, intersect_lines, measure_edges
from .labelling import CubeCandidate

__all__ = ["FaceConfig", "CandidateSearch", "find_cube_candidates"]

#: Largest area a face's quadrilateral may add to its (shrunk) polygon: the cut-off corners.
_MAX_CUT_FRACTION = 0.35


@dataclass(frozen=True)
class FaceConfig:
    """How faces are found (pixels and grey levels, DN, of the raw image).

    Attributes
    ----------
    smooth_sigma_px : float
        Gaussian smoothing before the gradient.
    edge_floor : float
        Lowest gradient threshold, DN per pixel.
    edge_noise_factor : float
        The threshold is at least this many times the region's median gradient.
    min_face_area_px : int
        Smallest face interior (the region inside the edge bands), pixels.
    max_face_fraction : float
        Largest face interior as a fraction of the region's area.
    min_solidity : float
        Smallest area / convex-hull area of a face interior.
    jagged_px_per_px : float
        Pixels per unit of hull perimeter that a face interior may lack before its solidity
        is judged: along a slanted side the eroded interior is a staircase whose steps the
        hull spans (up to ~0.5 px per unit length), a large part of a thin face's area.
    edge_offset_px : float
        How far the interior's sides are pushed out before the edges are measured.
    edge_search_px : float
        Half-width of the sub-pixel edge search across each side.
    merge_px : float
        Corners of two faces closer than ``max(merge_px, 0.2 x the shorter side)`` coincide.
    min_corner_evidence : float
        A corner is observed when the gradient along both its edges, close to it, is at
        least this fraction of the gradient along the middle of those edges.
    """

    smooth_sigma_px: float = 1.0
    edge_floor: float = 2.5
    edge_noise_factor: float = 6.0
    min_face_area_px: int = 40
    max_face_fraction: float = 0.05
    min_solidity: float = 0.88
    jagged_px_per_px: float = 0.3
    edge_offset_px: float = 2.0
    edge_search_px: float = 4.0
    merge_px: float = 3.0
    min_corner_evidence: float = 0.5

    def __post_init__(self) -> None:
        if not (self.smooth_sigma_px > 0 and self.edge_floor > 0 and self.edge_search_px > 0):
            raise ValueError("smooth_sigma_px, edge_floor and edge_search_px must be > 0")
        if not (0 < self.min_solidity <= 1 and 0 < self.max_face_fraction <= 1):
            raise ValueError("min_solidity and max_face_fraction must be in (0, 1]")
        if not (0 <= self.jagged_px_per_px <= 0.5):
            raise ValueError(f"jagged_px_per_px must be in [0, 0.5], got {self.jagged_px_per_px}")


@dataclass(frozen=True)
class CandidateSearch:
    """What :func:`find_cube_candidates` found: counts for messages, and the candidates."""

    n_regions: int
    n_faces: int
    candidates: tuple[CubeCandidate, ...]


@dataclass(frozen=True)
class _Face:
    """A measured face: corners (4, 2) raw px with negative signed area; per corner its 2 lines."""

    corners: np.ndarray
    lines: tuple[tuple[EdgeLine, EdgeLine], ...]
    observed: np.ndarray
    face_id: int


def find_cube_candidates(grey: np.ndarray, camera: CameraModel, roi_xyxy,
                         config: FaceConfig = FaceConfig()) -> CandidateSearch:
    """Cube candidates (2-3 faces sharing edges) inside ``roi_xyxy`` = (x0, y0, x1, y1).

    Parameters
    ----------
    grey : ndarray (H, W) uint8
        The full raw image; every coordinate returned is in its pixels.
    """
    x0, y0, x1, y1 = roi_xyxy
    polygons, mag = _face_polygons(grey[y0:y1, x0:x1], config)
    faces = _measure_faces(grey, camera, [p + (x0, y0) for p in polygons], config)
    faces = [_with_corner_evidence(f, mag, (x0, y0), camera, config) for f in faces]
    return CandidateSearch(len(polygons), len(faces), tuple(_candidates(faces, camera, config)))


def _face_polygons(grey: np.ndarray, config: FaceConfig) -> tuple[list[np.ndarray], np.ndarray]:
    """Simplified convex hulls (n, 2) of face-like low-gradient components, and the gradient."""
    g = cv2.GaussianBlur(grey.astype(np.float32), (0, 0), config.smooth_sigma_px)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    mag = cv2.magnitude(gx, gy) / 8.0  # Sobel's 3x3 kernel sums to 8: DN per pixel
    thr = max(config.edge_floor, config.edge_noise_factor * float(np.median(mag[::4, ::4])))
    interior = cv2.erode((mag < thr).astype(np.uint8), np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(interior, connectivity=4)
    h, w = grey.shape
    max_area = config.max_face_fraction * h * w
    out = []
    for i in range(1, n):
        x, y, bw, bh, area = stats[i]
        if not config.min_face_area_px <= area <= max_area or x == 0 or y == 0 or x + bw >= w or y + bh >= h:
            continue  # too small (glints, noise), too large (water, deck) or cut by the border
        mask = (lab[y:y + bh, x:x + bw] == i).astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        hull = cv2.convexHull(max(contours, key=len))
        perimeter = cv2.arcLength(hull, True)
        # A contour through pixel centres encloses about half a pixel per unit length less
        # than the pixels themselves; the staircase of slanted sides is forgiven too (a thin
        # face: a top seen from low down, a side seen nearly edge-on).
        lacking = config.jagged_px_per_px * perimeter
        if (area + lacking) / (cv2.contourArea(hull) + perimeter / 2 + 1e-9) < config.min_solidity:
            continue
        poly = cv2.approxPolyDP(hull, max(1.0, 0.03 * perimeter), True).reshape(-1, 2)
        if 4 <= len(poly) <= 7:
            out.append(poly.astype(float) + (x, y))
    return out, mag


def _quad_sides(poly: np.ndarray):
    """The 4 sides of a convex polygon that make the quadrilateral it is, or None.

    Of the ways to keep 4 of the polygon's n (4..7) sides, the one whose extended lines
    enclose the polygon in the smallest convex quadrilateral wins; it must add at most
    ``_MAX_CUT_FRACTION`` of the polygon's area (the corners cut off by an occluder).
    Returns (sides (4, 2, 2), adjacent (4,)): ``adjacent[j]`` is False when sides j-1 and
    j are not neighbours in the polygon - that corner is cut off, so it is not seen.
    """
    n = len(poly)
    area = abs(_signed_area(poly))
    best, best_excess = None, _MAX_CUT_FRACTION * area
    for keep in combinations(range(n), 4):
        sides = np.array([[poly[i], poly[(i + 1) % n]] for i in keep])
        corners = _quad_corners(sides)
        if corners is None or not _convex(corners) or not _encloses(corners, poly):
            continue
        excess = abs(_signed_area(corners)) - area
        if excess <= best_excess:
            adjacent = np.array([(keep[j - 1] + 1) % n == keep[j] for j in range(4)])
            best, best_excess = (sides, adjacent), excess
    return best


def _quad_corners(sides: np.ndarray) -> np.ndarray | None:
    """Intersections (4, 2) of consecutive side lines; None when two are nearly parallel."""
    out = []
    for j in range(4):
        (a, b), (c, d) = sides[j - 1], sides[j]
        hit = _cross_point(a, _unit(b - a), c, _unit(d - c), None)
        if hit is None:
            return None
        out.append(hit)
    return np.array(out)


def _encloses(quad: np.ndarray, pts: np.ndarray, tol_px: float = 0.5) -> bool:
    """True when every point lies inside the convex quadrilateral (or within ``tol_px``)."""
    sign = np.sign(_signed_area(quad))
    for j in range(4):
        a, e = quad[j], _unit(quad[(j + 1) % 4] - quad[j])
        # Distance to the left of edge j (inside for positive orientation), pixels.
        inside = sign * (e[0] * (pts[:, 1] - a[1]) - e[1] * (pts[:, 0] - a[0]))
        if np.any(inside < -tol_px):
            return False
    return True


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _measure_faces(grey, camera: CameraModel, polygons, config: FaceConfig) -> list[_Face]:
    """Sub-pixel face quadrilaterals from the coarse polygons (all edges in one batch)."""
    quads = [q for q in (_quad_sides(p) for p in polygons) if q is not None]
    if not quads:
        return []
    ends = np.array([_search_segments(sides, adj, config.edge_offset_px) for sides, adj in quads])
    xyn = camera.normalized_from_pixels(ends.reshape(-1, 2))
    # A 3-D segment between points on the two end rays projects onto the same image line.
    rays = np.column_stack([xyn, np.ones(len(xyn))]).reshape(-1, 2, 3)
    # No extra trim or narrowed windows at acute corners: a thin face seen edge-on would keep
    # too few points, and these faces only have to name the corners; the tracker then
    # measures the model.
    search = EdgeSearch(radius_px=config.edge_search_px, spacing_px=1.0, trim_px=2.0, min_points=4,
                        corner_clearance_px=0.0, corner_gap_px=0.0)
    lines = measure_edges(grey, camera, rays, search)
    faces = []
    for q, (sides, adjacent) in enumerate(quads):
        ls = lines[4 * q: 4 * q + 4]
        if all(ln is not None for ln in ls):
            face = _face_from_lines(camera, ls, sides, adjacent, len(faces))
            if face is not None:
                faces.append(face)
    return faces


def _search_segments(sides: np.ndarray, adjacent: np.ndarray, offset_px: float) -> np.ndarray:
    """Where to measure each side (4, 2, 2): the coarse quadrilateral pushed out by ``offset_px``.

    A side runs between the intersections of its neighbours' lines, except next to a
    hidden corner, where it stops at the polygon's own vertex (beyond lies the occluder).
    """
    centre = sides.reshape(-1, 2).mean(axis=0)
    moved = []
    for a, b in sides:
        d = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9)
        nrm = np.array([-d[1], d[0]])
        nrm = nrm if nrm @ ((a + b) / 2 - centre) > 0 else -nrm
        moved.append((a + offset_px * nrm, d))
    out = np.empty((4, 2, 2))
    for j in range(4):
        (p, d), (pp, dp), (pn, dn) = moved[j], moved[j - 1], moved[(j + 1) % 4]
        start, end = sides[j] + (p - sides[j][0])
        if adjacent[j]:
            start = _cross_point(pp, dp, p, d, start)
        if adjacent[(j + 1) % 4]:
            end = _cross_point(p, d, pn, dn, end)
        out[j] = (start, end)
    return out


def _cross_point(p, d, q, e, fallback):
    """Intersection of the lines p + s d and q + u e (``fallback`` when nearly parallel)."""
    det = -d[0] * e[1] + d[1] * e[0]
    if abs(det) < 0.17:  # within 10 degrees of parallel
        return fallback
    s = (-(q - p)[0] * e[1] + (q - p)[1] * e[0]) / det
    return p + s * d


def _face_from_lines(camera: CameraModel, lines, sides, adjacent, face_id: int) -> _Face | None:
    corners, pairs = [], []
    for j in range(4):
        hit = intersect_lines([lines[j - 1], lines[j]])
        if hit is None:
            return None
        corners.append(hit[0])
        pairs.append((lines[j - 1], lines[j]))
    raw = _raw_from_undistorted(camera, np.array(corners))
    # Each line lies within the search band of its side, so the quadrilateral can only be
    # wrong by folding over (not convex) or by shrinking inside the coarse interior.
    if not _convex(raw) or abs(_signed_area(raw)) < abs(_signed_area(sides[:, 0])):
        return None
    observed = np.asarray(adjacent, dtype=bool)
    if _signed_area(raw) > 0:  # orient like the model faces (see CubeCandidate.faces)
        order = [0, 3, 2, 1]
        raw, observed, pairs = raw[order], observed[order], [pairs[i] for i in order]
    return _Face(raw, tuple(pairs), observed, face_id)


def _with_corner_evidence(face: _Face, mag: np.ndarray, origin, camera: CameraModel,
                          config: FaceConfig) -> _Face:
    """Also mark corners hidden whose edges fade out before reaching them (an occluder)."""
    observed = face.observed.copy()
    for j in range(4):
        for other in (j - 1, (j + 1) % 4):
            a, b = face.corners[j], face.corners[other]
            length = float(np.linalg.norm(b - a))
            near = np.linspace(2.0, 2.0 + max(3.0, 0.25 * length), 6) / length
            middle = np.linspace(0.3, 0.7, 9)
            g_near = _sample(mag, origin, camera, a, b, near)
            g_mid = _sample(mag, origin, camera, a, b, middle)
            if np.median(g_near) < config.min_corner_evidence * np.median(g_mid):
                observed[j] = False
    return _Face(face.corners, face.lines, observed, face.face_id)


def _sample(mag, origin, camera: CameraModel, a, b, fractions) -> np.ndarray:
    """Gradient magnitude at fractions along the (distortion-curved) edge from a to b."""
    ua, ub = camera.undistorted_pixels(np.array([a, b]))
    pts = _raw_from_undistorted(camera, ua + fractions[:, None] * (ub - ua)) - origin
    m = cv2.remap(mag, pts[:, 0:1].astype(np.float32), pts[:, 1:2].astype(np.float32),
                  cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return m.reshape(-1)


def _convex(xy: np.ndarray) -> bool:
    e = np.roll(xy, -1, axis=0) - xy
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    return bool(np.all(cross > 0) or np.all(cross < 0))


def _signed_area(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _raw_from_undistorted(camera: CameraModel, xy_und: np.ndarray) -> np.ndarray:
    """Undistorted pixels (N, 2) (ideal camera with the same K) back to raw pixels (N, 2)."""
    K = camera.camera_matrix
    xn = (np.asarray(xy_und, dtype=float).reshape(-1, 2) - [K[0, 2], K[1, 2]]) / [K[0, 0], K[1, 1]]
    return camera.project(np.column_stack([xn, np.ones(len(xn))]))


def _shared_edge(f: _Face, g: _Face, tol: float) -> list[tuple[int, int]] | None:
    """Matched corner pairs (i in f, j in g) when f and g share exactly one edge."""
    d = np.linalg.norm(f.corners[:, None] - g.corners[None], axis=2)
    pairs = [(int(i), int(j)) for i, j in zip(*np.nonzero(d < tol))]
    if len(pairs) != 2:
        return None
    (i1, j1), (i2, j2) = pairs
    # Consistently oriented faces traverse a shared edge in opposite directions.
    if (i1 + 1) % 4 == i2 and (j2 + 1) % 4 == j1 or (i2 + 1) % 4 == i1 and (j1 + 1) % 4 == j2:
        return pairs
    return None


def _candidates(faces: list[_Face], camera: CameraModel, config: FaceConfig) -> list[CubeCandidate]:
    """Groups of 3 mutually adjacent faces (with a common corner), else adjacent pairs."""
    links = {}
    for a in range(len(faces)):
        for b in range(a + 1, len(faces)):
            side = min(_min_side(faces[a]), _min_side(faces[b]))
            pairs = _shared_edge(faces[a], faces[b], max(config.merge_px, 0.2 * side))
            if pairs is not None:
                links[(a, b)] = pairs
    groups = [(a, b, c) for (a, b) in links for c in range(b + 1, len(faces))
              if (a, c) in links and (b, c) in links]
    in_triple = {frozenset(p) for g in groups for p in ((g[0], g[1]), (g[0], g[2]), (g[1], g[2]))}
    groups += [p for p in links if frozenset(p) not in in_triple]
    out = [_group_candidate([faces[i] for i in g], g, links, camera) for g in groups]
    return [c for c in out if c is not None]


def _min_side(f: _Face) -> float:
    return float(np.min(np.linalg.norm(np.roll(f.corners, -1, axis=0) - f.corners, axis=1)))


def _group_candidate(faces, group, links, camera: CameraModel) -> CubeCandidate | None:
    """Merge the faces' coinciding corners (union-find) into one candidate."""
    parent = list(range(4 * len(faces)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for ia, a in enumerate(group):
        for ib, b in enumerate(group):
            for i, j in links.get((a, b), []):
                parent[root(4 * ia + i)] = root(4 * ib + j)
    roots = sorted({root(i) for i in range(len(parent))})
    if len(roots) != (7 if len(faces) == 3 else 6):
        return None
    index = {r: k for k, r in enumerate(roots)}
    members: list[list[int]] = [[] for _ in roots]
    for i in range(len(parent)):
        members[index[root(i)]].append(i)
    xy, observed = [], []
    for m in members:
        # All lines through the corner, from every face that has it.
        hit = intersect_lines([ln for i in m for ln in faces[i // 4].lines[i % 4]])
        if hit is None:
            return None
        xy.append(hit[0])
        observed.append(all(faces[i // 4].observed[i % 4] for i in m))
    cycles = tuple(tuple(index[root(4 * f + i)] for i in range(4)) for f in range(len(faces)))
    return CubeCandidate(_raw_from_undistorted(camera, np.array(xy)), np.array(observed), cycles,
                         tuple(f.face_id for f in faces))
