"""Sub-pixel edge measurement along predicted model edges, and corners from line fits.

Why not ``cornerSubPix``: it is made for chessboard saddle points and is biased by
0.2-0.8 px on the L- and Y-shaped corners of a cube (field notes). Instead, every visible
model edge is sampled along its predicted image position; at each sample the intensity
profile across the edge is searched for the gradient peak nearest the prediction, whose
sub-pixel position is the gradient's centroid under a Gaussian window centred on that
position itself (:func:`_centroid_offsets`, free of pixel-locking bias), narrowed near
an acute corner so that the other edge's step stays outside it (``EdgeSearch.corner_gap_px``);
the edge points are undistorted and a straight line is fitted to them by weighted total
least squares (weights = gradient strength); corners are intersections of their edges'
lines. Lens distortion curves straight edges in the raw image, which is why the fit is done
on undistorted points. Beside a face seen nearly edge-on (a sliver a few pixels wide, whose
far edge would lie inside the centroid window) the edge point comes from a model of two
blurred steps fitted to the pixels instead (:mod:`~vesselmotion.vision.two_step`).

A still scene can also come with a background plate, the scene without the target: then the
profile across each silhouette is cleared of the background's texture before its centroid is
taken (:func:`_background_corrected`). Beside a low-contrast silhouette (a dark side face on
a textured floor) that texture moves the edge by the same 0.07-0.12 px in every frame, which
averaging frames cannot remove; with the plate it moved by 0.001-0.006 px.

Coordinates: raw pixels as in formats.md (origin at the centre of the top-left pixel);
"undistorted pixels" are those of an ideal camera with the same matrix K and no distortion.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.special import ndtr

from .camera import CameraModel
from .two_step import crowding_separation, two_step_offsets

__all__ = [
    "intersect_line_sets",
    "EdgeSearch",
    "EdgeLine",
    "sample_segments",
    "measure_edges",
    "intersect_lines",
]


@dataclass(frozen=True)
class EdgeSearch:
    """How edges are searched.

    Attributes
    ----------
    radius_px : float
        Half-length of the search profile across the predicted edge, pixels.
    spacing_px : float
        Distance between samples along the edge, pixels. Neighbouring samples share the
        blur and the compression blocks: 1.5 px was as accurate as 1 px on every benchmark
        clip (or better: 0.306 against 0.340 mm sway, seed 1) with a third fewer samples;
        2 px was worse at 1080p.
    trim_px : float
        Samples closer than this to either end of the edge are skipped: near a corner the
        profile mixes the two edges that meet there.
    min_points : int
        Fewest accepted edge points for a line to be reported.
    max_samples : int
        Most samples along one edge: a longer edge is sampled more sparsely. Its errors are
        correlated over many pixels (compression blocks), so denser samples would add time,
        not information (a hull's sheer line spans 600 px and more).
    corner_clearance_px : float
        Where two measured edges meet at an acute angle theta, the end is trimmed to
        ``corner_clearance_px / tan(theta)`` (:func:`corner_trims`); 0 turns this off. 3 px
        was best of 2, 3 and 4 on the benchmark clip and on the static tests.
    corner_gap_px : float
        Near an acute corner the other edge crosses a sample's profile ``t tan theta`` px
        away (a sample ``t`` px from the corner, the edges ``theta`` apart), and its blurred
        step inside the centroid window pulls the point towards it. The trim keeps the
        nearest samples out where the edge can afford it; for the rest the window is
        narrowed, symmetrically (so that it stays unbiased), to end ``corner_gap_px`` short
        of the other edge (~2.5 blur sigmas), its sigma in proportion (half-width / 2.5 as
        the full window's 3 / 1.2), and the coarse peak is looked for within it. Closer in,
        where it would be narrower than ``min_window_px``, the two blurred steps merge and
        the sample is skipped; its edge is then fitted from as few as
        ``CORNERED_MIN_POINTS`` (a small cube's scale rests on its short edges). Measured on
        the static bench's pitch +45 deg cube (mean of 100 noisy frames, at the true pose): a
        17 px edge between two side faces, too short for its trim, whose end meets the
        floor's silhouette at 32 deg, had its points 2.9, 4.4 and 6.0 px from that corner
        off by 0.58, 0.42 and 0.18 px with the full window; on an exact render of that
        corner its line's end was 1.4 px off with the full window, 0.08 px narrowed. 0 turns
        the narrowing off.
    min_window_px : float
        Narrowest centroid half-width (px) a sample is measured with.
    crowding_clearance_px : float
        Samples closer than this (raw pixels) to an image edge the model does not measure
        (the ``crowding`` edges of a face seen nearly edge-on,
        :class:`~vesselmotion.vision.cuboid.CuboidView`) are not measured by the centroid:
        that edge's blurred step would lie inside the centroid window (+-3 px) and pull the
        point over. On a cube raised to the camera's height, its top face a 3-4 px sliver,
        the edges beside the sliver were 0.3-0.7 px off and a corner 0.7 px. Such samples
        are measured by the two-step fit (``crowding_fit``) or skipped.
    crowding_fit : bool
        Where a crowding edge runs beside the measured one (within 30 deg, 1.2 px or more
        away), measure the edge point by a model of the two blurred steps fitted to the
        pixels (:func:`~vesselmotion.vision.two_step.two_step_offsets`) instead of skipping
        it. A sliver that runs the whole length of an edge (a cube at the camera's height)
        would otherwise leave no points at all.
    """

    radius_px: float = 4.0
    spacing_px: float = 1.5
    trim_px: float = 2.5
    min_points: int = 6
    max_samples: int = 120
    corner_clearance_px: float = 3.0
    corner_gap_px: float = 2.0
    min_window_px: float = 1.0
    crowding_clearance_px: float = 5.0
    crowding_fit: bool = True


@dataclass(frozen=True)
class EdgeLine:
    """A fitted straight edge in undistorted pixels: points x with ``normal . x = offset``.

    Attributes
    ----------
    normal : ndarray (2,)
        Unit normal.
    offset : float
        Signed distance of the line from the origin, undistorted pixels.
    sigma_px : float
        Standard deviation of the offset (from the fit residuals), pixels.
    n_points : int
        Edge points the fit used.
    polarity : float
        +1 or -1: sign of the intensity gradient along the search direction.
    strength : float
        Median gradient magnitude at the accepted edge points (grey levels per pixel).
    span_px : float
        Length of edge the accepted points cover (n points at a spacing s cover n x s).
    """

    normal: np.ndarray
    offset: float
    sigma_px: float
    n_points: int
    polarity: float
    strength: float
    span_px: float = 0.0


def sample_segments(camera: CameraModel, ends_cam_m: np.ndarray, spacing_px: float, trim_px: float,
                    max_samples: int | None = None, corner_clearance_px: float = 0.0, keep_px: float = 0.0):
    """Sample points along 3-D segments, projected with distortion (at most ``max_samples``
    per segment: a longer one is sampled more sparsely).

    Parameters
    ----------
    ends_cam_m : ndarray (E, 2, 3)
        Segment end points in camera axes, metres.
    trim_px : float
        Length not sampled at each end, pixels; more at acute corners when
        ``corner_clearance_px`` > 0 (:func:`corner_trims`, which ``keep_px`` bounds).

    Returns
    -------
    xy_px : ndarray (M, 2)
        Raw-pixel sample positions of all segments, concatenated.
    normal : ndarray (M, 2)
        Unit normals of the projected segment at each sample (raw image).
    seg : ndarray (M,) of int
        Index of the segment each sample belongs to.
    corner_px : ndarray (M,)
        Distance along the sample's profile to the other edge of the nearest acute corner
        (``t tan theta``, t px from the corner), pixels; inf where neither end has one.
    """
    ends = np.asarray(ends_cam_m, dtype=float).reshape(-1, 2, 3)
    if ends.shape[0] == 0:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty(0, dtype=int), np.empty(0)
    # One projection for the segment ends first (their image lengths set the sampling).
    ends_px = camera.project(ends.reshape(-1, 3)).reshape(-1, 2, 2)
    length = np.linalg.norm(ends_px[:, 1] - ends_px[:, 0], axis=1)
    tan = acute_corner_tan(ends, ends_px)
    trims = corner_trims(ends, ends_px, trim_px, corner_clearance_px, keep_px, tan)
    # Each edge's samples: evenly spaced over its usable length, centred on it.
    usable = length - trims[:, 0] - trims[:, 1]
    sampled = np.flatnonzero(usable > spacing_px)
    if sampled.size == 0:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty(0, dtype=int), np.empty(0)
    usable = usable[sampled]
    step = (np.full(sampled.size, float(spacing_px)) if max_samples is None
            else np.maximum(spacing_px, usable / max(max_samples - 1, 1)))
    n = (usable // step).astype(int) + 1
    seg = np.repeat(sampled, n)
    first = np.repeat(trims[sampled, 0] + 0.5 * (usable - (n - 1) * step), n)
    k = np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)
    a_px = first + k * np.repeat(step, n)
    f = a_px / length[seg]
    with np.errstate(invalid="ignore"):  # 0 x inf: a sample on an end that meets no corner
        corner = np.fmin(np.where(np.isfinite(tan[seg, 0]), a_px * tan[seg, 0], np.inf),
                         np.where(np.isfinite(tan[seg, 1]), (length[seg] - a_px) * tan[seg, 1], np.inf))
    eps = 1e-3
    a, b = ends[seg, 0], ends[seg, 1] - ends[seg, 0]
    P = np.concatenate([a + f[:, None] * b,
                        a + np.minimum(f + eps, 1.0)[:, None] * b,
                        a + np.maximum(f - eps, 0.0)[:, None] * b])
    proj = camera.project(P).reshape(3, -1, 2)
    xy = proj[0]
    d = proj[1] - proj[2]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return xy, normal, seg, corner


def acute_corner_tan(ends_cam_m: np.ndarray, ends_px: np.ndarray) -> np.ndarray:
    """Per edge end (E, 2): tan of the angle in the image to the most acute other edge that
    shares that end's 3-D point; inf where none meets it at less than 90 deg."""
    ends = np.asarray(ends_cam_m, dtype=float).reshape(-1, 2, 3)
    E = ends.shape[0]
    px = np.asarray(ends_px, dtype=float).reshape(E, 2, 2)
    if E < 2:
        return np.full((E, 2), np.inf)
    pts = ends.reshape(-1, 3)  # end k of edge e is row 2e + k
    tol = 1e-9 * max(float(np.abs(pts).max()), 1.0)
    # Ends that share a point are neighbours once the rows are sorted: group them there
    # instead of comparing every end with every other (this runs every frame).
    order = np.lexsort(pts.T[::-1])
    sp = pts[order]
    group = np.concatenate([[0], np.cumsum(np.abs(sp[1:] - sp[:-1]).max(axis=1) > tol)])
    leave = (px[:, ::-1] - px).reshape(-1, 2)  # from each end towards the edge's other end
    leave /= np.maximum(np.linalg.norm(leave, axis=1, keepdims=True), 1e-9)
    cos = np.full(2 * E, -1.0)
    for k in range(1, int(np.bincount(group).max())):  # pairs k apart within a group
        same = group[k:] == group[:-k]
        i, j = order[:-k][same], order[k:][same]
        other = (i >> 1) != (j >> 1)  # the two ends of one edge do not make a corner
        i, j = i[other], j[other]
        c = np.einsum("ij,ij->i", leave[i], leave[j])
        np.maximum.at(cos, i, c)
        np.maximum.at(cos, j, c)
    tan = np.sqrt(np.maximum(1 - cos * cos, 1e-12)) / np.maximum(cos, 1e-12)
    return np.where(cos > 1e-6, tan, np.inf).reshape(E, 2)


def corner_trims(ends_cam_m: np.ndarray, ends_px: np.ndarray, trim_px: float, clearance_px: float,
                 keep_px: float = 0.0, tan=None) -> np.ndarray:
    """Per edge end (E, 2), the length (px) not sampled: ``trim_px``, and more where another
    of the edges meets this one at that end at an acute angle in the image.

    A sample ``t`` px from the corner along edge A has edge B (at angle theta) ``t tan theta``
    away along its profile; closer than ``clearance_px`` B's blurred step lies inside the
    centroid window and pulls the edge point towards B (0.2-0.4 px measured 2.5-4 px from
    the corner of a narrow face on an exactly rendered cube). So the end is trimmed to
    ``clearance_px / tan theta``, at most a third of the edge, and never so much that less
    than ``keep_px`` of it is left (a small, far face still needs enough points for its
    lines). Ends are shared when their 3-D points coincide; ``ends_px`` (E, 2, 2) are their
    projections; ``tan`` (E, 2), optional: :func:`acute_corner_tan` of them, if at hand.
    """
    ends = np.asarray(ends_cam_m, dtype=float).reshape(-1, 2, 3)
    E = ends.shape[0]
    out = np.full((E, 2), float(trim_px))
    if E < 2 or clearance_px <= 0:
        return out
    px = np.asarray(ends_px, dtype=float).reshape(E, 2, 2)
    length = np.linalg.norm(px[:, 1] - px[:, 0], axis=1)
    tan = (acute_corner_tan(ends, px) if tan is None else np.asarray(tan)).reshape(-1)
    want = np.where(np.isfinite(tan), np.minimum(clearance_px / tan, np.repeat(length, 2) / 3), 0.0)
    out = np.maximum(out, want.reshape(E, 2))
    # The extra trim gives way on edges too short to afford it, half from each end.
    extra = out - trim_px
    room = np.maximum(length - 2 * trim_px - keep_px, 0.0)
    scale = np.where(extra.sum(axis=1) > room, room / np.maximum(extra.sum(axis=1), 1e-9), 1.0)
    return trim_px + extra * scale[:, None]


def _profile_maps(xy: np.ndarray, normal: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap`` maps (M, K) float32 of the points ``xy + normal * k`` (profiles along the
    normals), computed in float64 and rounded once into the float32 maps."""
    shape = (xy.shape[0], k.shape[0])
    mx, my = np.empty(shape, np.float32), np.empty(shape, np.float32)
    np.add(xy[:, 0:1], normal[:, 0:1] * k, out=mx, casting="same_kind")
    np.add(xy[:, 1:2], normal[:, 1:2] * k, out=my, casting="same_kind")
    return mx, my


def _profile_peaks(image: np.ndarray, xy: np.ndarray, normal: np.ndarray, radius_px: float,
                   polarity: np.ndarray, half=None, background=None, outside=None):
    """Sub-pixel gradient peak along each profile (coarse peak, then centroid).

    Returns (offset_px (M,), strength (M,), sign (M,), valid (M,)). ``polarity`` (M,) is
    +1/-1 where the edge's sign is known, 0 where any sign is accepted. ``half`` (M,),
    optional: each sample's centroid half-width (:func:`_centroid_offsets`); ``background``
    and ``outside``: see :func:`_centroid_offsets`.
    """
    r = int(np.ceil(radius_px)) + 2  # +1 for the gradient, +1 for the peak test
    k = np.arange(-r, r + 1, dtype=np.float32)
    mx, my = _profile_maps(xy, normal, k)
    prof = cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    prof = prof.astype(np.float32)
    g = 0.5 * (prof[:, 2:] - prof[:, :-2])  # gradient at k[1:-1]
    sign_known = polarity != 0
    gs = np.where(sign_known[:, None], g * polarity[:, None], np.abs(g))
    centre = g.shape[1] // 2
    inner = int(np.floor(radius_px))
    lo, hi = centre - inner, centre + inner
    window = gs[:, lo:hi + 1]
    dist = np.abs(np.arange(window.shape[1]) - inner)
    if half is not None:
        # Near an acute corner the other edge's peak lies further out: there the search
        # stops where the centroid's narrowed window does.
        h = np.asarray(half)
        window = np.where(dist[None, :] <= np.where(h < CENTROID_HALF_PX, h, np.inf)[:, None], window, 0)
    # Among strong local maxima take the one nearest the prediction: a neighbouring parallel
    # edge (a narrow face seen obliquely) must not win over the right one.
    left = gs[:, lo - 1:hi]
    right = gs[:, lo + 1:hi + 2]
    is_max = (window >= left) & (window > right)
    strong = window >= 0.5 * window.max(axis=1, keepdims=True)
    cand = is_max & strong & (window > 0)
    score = np.where(cand, dist[None, :], 10**6)
    j = np.argmin(score, axis=1)
    rows = np.arange(len(j))
    valid = cand[rows, j]
    jj = j + lo
    sign = np.where(sign_known, polarity, np.sign(g[rows, jj]))
    coarse = (jj - centre).astype(np.float32)
    offset = _centroid_offsets(image, xy, normal, coarse, sign, half, background, outside)
    return offset.astype(float), np.maximum(gs[rows, jj], 1e-3).astype(float), sign, valid


#: The edge point's position is the centroid of the gradient under a Gaussian window of this
#: standard deviation (px), limited to +-CENTROID_HALF_PX around the window's centre, which
#: follows the estimate (at most CENTROID_CAP_PX from the coarse peak), on a profile of step
#: CENTROID_STEP_PX.
CENTROID_WINDOW_SIGMA_PX = 1.2
CENTROID_HALF_PX = 3.0
CENTROID_CAP_PX = 0.6
CENTROID_STEP_PX = 0.25
#: A gradient against the edge's sign deeper than this fraction of the profile's peak is
#: another edge's step, not texture or noise (their gradients keep their sign).
CENTROID_OPPOSITE_STEP = 0.5

_K = np.arange(-(CENTROID_HALF_PX + CENTROID_CAP_PX) - 2 * CENTROID_STEP_PX - 0.5,
               CENTROID_HALF_PX + CENTROID_CAP_PX + 2 * CENTROID_STEP_PX + 0.5 + 1e-6,
               CENTROID_STEP_PX, dtype=np.float32)
_N = int(round(0.5 / CENTROID_STEP_PX))  # central difference over 1 px
_KK = _K[_N:-_N]
_INV2 = np.float32(-0.5 / CENTROID_WINDOW_SIGMA_PX**2)
_WINDOW0 = (np.exp(_KK * _KK * _INV2) * (np.abs(_KK) <= CENTROID_HALF_PX)).astype(np.float32)


def _centroid_offsets(image, xy, normal, coarse, sign, half=None, background=None, outside=None):
    """Edge positions (px along the normal): gradient centroids under a window centred on them.

    Why this estimator. A centroid over a window fixed around the coarse (whole-pixel) peak,
    with the gradient thresholded to ignore tails, is pulled towards the window's centre by
    up to 0.017 px for a 0.7-px blur ("pixel locking"): for an edge nearly aligned with the
    pixel grid the pull has the same sign all along it and does not average out, and as the
    vessel moves it comes and goes with the sub-pixel phase. Here the window is a Gaussian
    (sigma 1.2 px, cut at +-3 px) *centred on the estimate itself*: for a symmetric gradient
    profile the only fixed point is its centre, so the estimate is unbiased (0.0007 px on an
    exactly rendered edge, tests/vision/test_edges_subpixel.py) and, with no threshold
    throwing samples away, less noisy. The gradient is not clipped at zero (see the code):
    on the static tests (100 frames per pose) that lowered the errors with the edge
    refinement from 0.232 to 0.206 mm at 10 mm and from 0.109 to 0.090 % from 150 mm up,
    and those of the corner solve too: the floor's texture beside a silhouette no longer
    pulls its points outwards. Two steps reach the fixed point: the first with the
    window at the coarse peak, the second re-centred, each step enlarged by the factor that
    a Gaussian window under a Gaussian profile shrinks it by (1 / (1 - var / sigma^2), var the
    weighted variance; exact for Gaussian profiles). The estimate stays within 0.6 px of the
    coarse peak (the nearest strong maximum), so that a neighbouring edge cannot drag it away.
    On the benchmark clips this lowered the RMSE by 1-7 % at crf 20 and by 18 % on the
    laboratory-quality recording (crf 16).

    ``half`` (M,), optional: per-sample half-widths <= CENTROID_HALF_PX (narrower near an
    acute corner, :class:`EdgeSearch` ``corner_gap_px``), the window's sigma scaled with them.

    ``background`` (H, W) float32, optional: the scene without the target (a background
    plate), and ``outside`` (M,): +1 or -1, the side of each sample's normal where the
    background lies (a silhouette), 0 where the target lies on both sides. Those samples'
    profiles are corrected for the background's texture (:func:`_background_corrected`)
    and measured again from the first estimate.
    """
    c0 = coarse.astype(np.float32)
    base = xy + normal * c0[:, None]
    mx, my = _profile_maps(base, normal, _K)
    prof = cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
    d, var = _centroid_steps(prof, c0, sign, half)
    if background is None or outside is None:
        return c0 + d
    side = np.asarray(outside, dtype=np.float32)
    sil = np.flatnonzero(side != 0)
    if sil.size == 0:
        return c0 + d
    plate = cv2.remap(background, mx[sil], my[sil], cv2.INTER_LINEAR,
                      borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
    half_sil = None if half is None else np.asarray(half)[sil]
    sigma = _blur_sigma(var[sil], half_sil)
    prof[sil] = _background_corrected(prof[sil], plate, _K[None, :] - d[sil, None], side[sil], sigma)
    d[sil] = _centroid_steps(prof[sil], c0[sil], np.asarray(sign)[sil], half_sil)[0]
    return c0 + d


def _blur_sigma(var: np.ndarray, half=None) -> float:
    """The edges' blur (Gaussian sigma, px) from the centroids' weighted gradient variances:
    a Gaussian profile of variance s^2 under the Gaussian window (sigma_w) has weighted
    variance s^2 sigma_w^2 / (s^2 + sigma_w^2). One value for the image (the camera's
    blur), the median over the full-window samples, within [0.3, 2] px."""
    v = np.asarray(var, dtype=float)
    if half is not None:
        v = v[np.asarray(half) >= CENTROID_HALF_PX] if np.any(np.asarray(half) >= CENTROID_HALF_PX) else v
    vw = CENTROID_WINDOW_SIGMA_PX**2
    v = v[np.isfinite(v) & (v > 0) & (v < 0.95 * vw)]
    if v.size == 0:
        return BACKGROUND_BLUR_PX
    s2 = float(np.median(v * vw / (vw - v)))
    return float(np.clip(np.sqrt(s2), 0.3, 2.0))


#: The blur assumed when the profiles do not tell it (px, Gaussian sigma).
BACKGROUND_BLUR_PX = 0.8


def _background_corrected(prof: np.ndarray, plate: np.ndarray, u: np.ndarray, side: np.ndarray,
                          sigma: float) -> np.ndarray:
    """A silhouette's profile with the background's texture taken out.

    Across a silhouette the image is the target's face F where it covers the pixel and the
    background f elsewhere, both blurred by the camera (G, sigma): I = G*(F (1 - H) + f H),
    H the background's side. With a background plate P = G*f (the scene without the
    target) and f locally linear (f0 + f1 x; G*(x H) = x G*H + sigma^2 (G*H)'), that is

        I = F (1 - B) + P B + s f1 sigma^2 N(x; sigma),   B = Phi(s x / sigma),

    B the blurred background fraction, s = +1 where the background lies along +x, N the
    Gaussian. The texture is what P adds beyond its value at the edge: the profile less
    ``(P - P(0)) B + s f1 sigma^2 N`` is that of the same edge against a uniform background
    of P(0), whose gradient is symmetric about the edge (f1 is P's slope at the edge).
    ``u`` (M, K): the profile's positions relative to the first estimate of the edge.
    """
    s = side[:, None]
    bg = ndtr(s * u / sigma).astype(np.float32)
    near = (np.abs(u) <= 1.5).astype(np.float32)
    cnt = np.maximum(near.sum(axis=1), 1.0)
    um = (u * near).sum(axis=1) / cnt
    pm = (plate * near).sum(axis=1) / cnt
    du = (u - um[:, None]) * near
    f1 = (du * (plate - pm[:, None])).sum(axis=1) / np.maximum((du * du).sum(axis=1), 1e-6)
    p0 = pm - f1 * um  # the plate's linear fit at u = 0, the edge
    gauss = np.exp(-0.5 * (u / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi))
    return prof - (plate - p0[:, None]) * bg - (s[:, 0] * f1)[:, None] * sigma**2 * gauss
def _centroid_steps(prof: np.ndarray, c0: np.ndarray, sign, half=None):
    """The centroid's two steps on profiles sampled at ``_K`` about ``c0``: the offsets
    from ``c0`` (M,) and the last step's weighted gradient variances (M,)."""
    g = prof[:, 2 * _N:] - prof[:, :-2 * _N]
    g *= (0.5 * np.asarray(sign, dtype=np.float32))[:, None]
    # The gradient keeps its sign: the background's texture and the sensor's noise add
    # gradients of either sign around the edge, which largely cancel in the centroid (a
    # second-order pull remains); clipped at 0 they would all pull, towards the textured
    # side. Where the profile holds a real step of the opposite sign (beyond
    # CENTROID_OPPOSITE_STEP x its peak: the far side of a narrow face), that step would
    # push the point away instead, so there the gradient is clipped at 0 as before.
    opposite = g.min(axis=1) < -CENTROID_OPPOSITE_STEP * g.max(axis=1)
    if opposite.any():
        g[opposite] = np.maximum(g[opposite], 0)
    d = np.zeros(len(c0), np.float32)
    if half is None:
        var_window, inv2, cut = np.float32(CENTROID_WINDOW_SIGMA_PX**2), _INV2, np.float32(CENTROID_HALF_PX)
    else:
        h = np.asarray(half, dtype=np.float32)
        sig = np.where(h < CENTROID_HALF_PX, h * np.float32(CENTROID_WINDOW_SIGMA_PX / CENTROID_HALF_PX),
                       np.float32(CENTROID_WINDOW_SIGMA_PX)).astype(np.float32)
        var_window, inv2, cut = sig * sig, (-0.5 / (sig * sig))[:, None], h[:, None]
    for step in range(2):
        if step == 0:
            # The window starts at the coarse peak (d = 0): the full one is precomputed, and
            # only the samples narrowed near a corner need theirs.
            u = np.broadcast_to(_KK, g.shape)
            w = g * _WINDOW0
            if half is not None:
                narrow = np.flatnonzero(h < CENTROID_HALF_PX)
                if narrow.size:
                    wn = np.exp((_KK * _KK)[None, :] * inv2[narrow]) * (np.abs(_KK)[None, :] <= cut[narrow])
                    w[narrow] = g[narrow] * wn
        else:
            u = _KK[None, :] - d[:, None]
            w = u * u
            w *= inv2
            np.exp(w, out=w)
            w *= g
            w *= np.abs(u) <= cut
        sw = np.maximum(w.sum(axis=1), 1e-6)
        wu = w * u
        delta = wu.sum(axis=1) / sw
        var = (wu * u).sum(axis=1) / sw - delta * delta
        delta /= np.clip(1 - var / var_window, 1 / 3, 1)
        d = np.clip(d + delta, -CENTROID_CAP_PX, CENTROID_CAP_PX)
    return d, var


def _fit_lines(pts: np.ndarray, w: np.ndarray, seg: np.ndarray, n_seg: int):
    """Weighted total-least-squares lines of all segments at once.

    Returns normal (E, 2), offset (E,), residual of every point (M,) and the weight sum
    per segment (E,), from closed-form weighted second moments.
    """
    sw = np.bincount(seg, w, n_seg)
    sw_safe = np.where(sw > 0, sw, 1.0)
    cx = np.bincount(seg, w * pts[:, 0], n_seg) / sw_safe
    cy = np.bincount(seg, w * pts[:, 1], n_seg) / sw_safe
    dx, dy = pts[:, 0] - cx[seg], pts[:, 1] - cy[seg]
    sxx = np.bincount(seg, w * dx * dx, n_seg)
    syy = np.bincount(seg, w * dy * dy, n_seg)
    sxy = np.bincount(seg, w * dx * dy, n_seg)
    theta = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # direction of the major axis
    normal = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    offset = normal[:, 0] * cx + normal[:, 1] * cy
    res = pts[:, 0] * normal[seg, 0] + pts[:, 1] * normal[seg, 1] - offset[seg]
    return normal, offset, res, sw


def measure_edges(image: np.ndarray, camera: CameraModel, ends_cam_m: np.ndarray,
                  search: EdgeSearch, polarity=None, crowding_cam_m=None, background=None,
                  outside=None) -> list[EdgeLine | None]:
    """Measure straight model edges in a raw greyscale image.

    Parameters
    ----------
    image : ndarray (H, W) uint8 or float32
    ends_cam_m : ndarray (E, 2, 3)
        Predicted edge end points in camera axes (metres).
    search : EdgeSearch
    polarity : array-like (E,) or None
        Expected gradient sign per edge (+1/-1), 0 or None where unknown.
    crowding_cam_m : ndarray (C, 2, 3), optional
        Image edges that are not measured but lie close to measured ones (camera axes,
        metres). Within ``search.crowding_clearance_px`` of them an edge point is fitted
        beside a parallel one (two steps, ``search.crowding_fit``) or not taken.
    background : ndarray (H, W), optional
        The scene without the target (a background plate, as ``image``: raw pixels, same
        size), for still scenes: the silhouettes' profiles are corrected for its texture
        (:func:`_background_corrected`).
    outside : array-like (E,), optional
        With ``background``: per edge +1 or -1, the side of its sample normals (the image
        direction from its first end to its second, turned +90 deg: ``(-d_y, d_x)``) where
        the background lies; 0 for an edge with the target on both sides.

    Returns
    -------
    list of EdgeLine or None, length E
        None where too few edge points were found.
    """
    ends = np.asarray(ends_cam_m, dtype=float).reshape(-1, 2, 3)
    E = ends.shape[0]
    pol_e = np.zeros(E) if polarity is None else np.asarray(polarity, dtype=float).reshape(E)
    if background is not None:
        background = np.asarray(background, dtype=np.float32)
        if background.shape != np.shape(image)[:2]:
            raise ValueError(f"the background plate is {background.shape[1]}x{background.shape[0]} px "
                             f"but the image {np.shape(image)[1]}x{np.shape(image)[0]} px")
    out_e = np.zeros(E) if outside is None else np.sign(np.asarray(outside, dtype=float).reshape(E))
    xy, normal, seg, corner = sample_segments(camera, ends, search.spacing_px, search.trim_px, search.max_samples,
                                              search.corner_clearance_px, (search.min_points + 2) * search.spacing_px)
    # The centroid window's half-width: narrowed near an acute corner, clear of its other edge.
    half = np.full(seg.size, CENTROID_HALF_PX)
    cornered = np.zeros(E, bool)
    if search.corner_gap_px > 0:
        room = corner - search.corner_gap_px
        keep = room >= search.min_window_px
        # Closer to the corner the two edges' blurred steps merge: no window separates them.
        # Such samples are skipped, and their edge is measured from fewer (an edge's extent
        # is what fixes a small target's scale: better 4 clean points than none).
        cornered = np.bincount(seg, ~keep, E) > 0
        half = np.minimum(room, CENTROID_HALF_PX)
        xy, normal, seg, half = xy[keep], normal[keep], seg[keep], half[keep]
    sep = None
    if crowding_cam_m is not None and len(crowding_cam_m) and seg.size:
        sep = crowding_separation(camera, xy, normal, crowding_cam_m, search.crowding_clearance_px)
        # Crowded samples without a parallel neighbour to fit beside (near a corner of the
        # sliver, or everywhere when the two-step fit is off) are skipped.
        keep = np.isnan(sep) | (np.isfinite(sep) & search.crowding_fit)
        xy, normal, seg, sep, half = xy[keep], normal[keep], seg[keep], sep[keep], half[keep]
    out: list[EdgeLine | None] = [None] * E
    if seg.size == 0:
        return out
    crowded = np.zeros(seg.size, bool) if sep is None else np.isfinite(sep)
    offset, strength, sign = np.zeros(seg.size), np.zeros(seg.size), np.zeros(seg.size)
    valid = np.zeros(seg.size, bool)
    # Each sample is measured once: by the centroid (its window narrowed near an acute
    # corner), or beside a sliver by the two-step fit.
    for idx, measure in ((np.flatnonzero(~crowded), None), (np.flatnonzero(crowded), two_step_offsets)):
        if idx.size == 0:
            continue
        if measure is None:
            h = half[idx]
            found = _profile_peaks(image, xy[idx], normal[idx], search.radius_px, pol_e[seg[idx]],
                                   h if bool((h < CENTROID_HALF_PX).any()) else None,
                                   background, None if background is None else out_e[seg[idx]])
        else:
            found = measure(image, xy[idx], normal[idx], sep[idx], search.radius_px, pol_e[seg[idx]])
        offset[idx], strength[idx], sign[idx], valid[idx] = found
    und = camera.undistorted_pixels(xy + normal * offset[:, None])
    need = np.where(cornered, min(search.min_points, CORNERED_MIN_POINTS), search.min_points)
    return _lines_from_points(und, strength, sign, seg, valid, E, need, crowded)


#: A point whose gradient peak is more than this many times its edge's median is another edge's.
STRENGTH_HI = 2.0


#: Fewest points an edge is fitted from when samples near an acute corner had to be skipped.
CORNERED_MIN_POINTS = 4


def _lines_from_points(pts, strength, sign, seg, valid, n_seg: int, min_points, crowded=None):
    """Robust line per segment: drop points whose strength is unlike their edge's (below 0.3
    or above 2 x its median: a peak more than twice as strong is another edge's), fit, drop
    points beyond 3 robust sigmas (at least 0.25 px), refit. ``crowded`` (M,) bool marks the
    points measured beside a sliver: their step is another one (face to sliver, not face to
    background), so their strengths are judged against their own median. ``min_points``:
    the fewest points a line is fitted from, one for all or per segment (n_seg,).

    The upper bound matters near corners: a weak edge's profiles there also cross the edge
    of a brighter neighbouring face, whose peak alone reaches half of the profile's maximum
    and is taken, 2-4 px off (a dark side face against the floor, 14 grey levels/px, beside
    the bright top face's edge, 40: on an exactly rendered cube this bent the side face's
    line by 2.5 px at the corner, and the strength weights let those points dominate the fit).
    """
    need = np.broadcast_to(np.asarray(min_points), (n_seg,))
    group = seg if crowded is None else 2 * seg + crowded
    med = _median_by_segment(strength, group, valid, 2 * n_seg)[group]
    keep = valid & (strength >= 0.3 * med) & (strength <= STRENGTH_HI * med)
    counts = np.bincount(seg, keep, n_seg)
    normal, off, res, _ = _fit_lines(pts[keep], strength[keep], seg[keep], n_seg)
    res_all = pts[:, 0] * normal[seg, 0] + pts[:, 1] * normal[seg, 1] - off[seg]
    # Mean absolute deviation x 1.25 estimates a Gaussian sigma without a per-edge median.
    mad = 1.25 * np.bincount(seg[keep], np.abs(res), n_seg) / np.maximum(counts, 1)
    keep &= np.abs(res_all) <= np.maximum(3 * mad, 0.25)[seg]
    counts = np.bincount(seg, keep, n_seg)
    normal, off, res, sw = _fit_lines(pts[keep], strength[keep], seg[keep], n_seg)
    sk, wk = seg[keep], strength[keep]
    var = np.bincount(sk, wk * res**2, n_seg) / np.where(sw > 0, sw, 1.0)
    sigma = np.sqrt(var * counts / np.maximum(counts - 2, 1) / np.maximum(counts, 1))
    pol = np.sign(np.bincount(sk, sign[keep], n_seg))
    med_strength = np.bincount(sk, wk, n_seg) / np.maximum(counts, 1)
    # Extent along each line: the coordinate along the direction (-n_y, n_x).
    along = -pts[keep, 0] * normal[sk, 1] + pts[keep, 1] * normal[sk, 0]
    lo = np.full(n_seg, np.inf)
    hi = np.full(n_seg, -np.inf)
    np.minimum.at(lo, sk, along)
    np.maximum.at(hi, sk, along)
    extent = np.where(counts > 1, hi - lo, 0.0)
    span = extent * counts / np.maximum(counts - 1, 1)
    out: list[EdgeLine | None] = []
    for e in range(n_seg):
        if counts[e] < need[e]:
            out.append(None)
        else:
            out.append(EdgeLine(normal[e], float(off[e]), float(sigma[e]), int(counts[e]),
                                float(pol[e]) or 1.0, float(med_strength[e]), float(span[e])))
    return out


def _median_by_segment(values, seg, mask, n_seg: int) -> np.ndarray:
    """Median of ``values[mask]`` per segment (0 where a segment has none)."""
    out = np.zeros(n_seg)
    v, sg = values[mask], seg[mask]
    if v.size == 0:
        return out
    order = np.lexsort((v, sg))
    v, sg = v[order], sg[order]
    counts = np.bincount(sg, minlength=n_seg)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    has = counts > 0
    lo = start + (counts - 1) // 2
    hi = start + counts // 2
    out[has] = 0.5 * (v[lo[has]] + v[hi[has]])
    return out


def intersect_lines(lines: list[EdgeLine]):
    """Least-squares intersection of two or more lines (undistorted pixels).

    Returns
    -------
    xy : ndarray (2,)
    sigma_px : float
        Root-mean-square of the position's standard deviations from the lines' offset
        uncertainties (a scalar uncertainty for weighting).
    None when fewer than two lines or they are nearly parallel (< 10 degrees apart).
    """
    if len(lines) < 2:
        return None
    N = np.array([ln.normal for ln in lines])
    d = np.array([ln.offset for ln in lines])
    w = 1.0 / np.array([max(ln.sigma_px, 1e-3) for ln in lines]) ** 2
    a = float(w @ (N[:, 0] * N[:, 0]))
    b = float(w @ (N[:, 0] * N[:, 1]))
    c = float(w @ (N[:, 1] * N[:, 1]))
    det = a * c - b * b
    # Reject nearly parallel lines: |sin| between the two most different normals < sin 10 deg.
    cross = np.abs(N[:, None, 0] * N[None, :, 1] - N[:, None, 1] * N[None, :, 0]).max()
    if cross < np.sin(np.radians(10)) or det <= 0:
        return None
    inv = np.array([[c, -b], [-b, a]]) / det
    xy = inv @ np.array([w @ (N[:, 0] * d), w @ (N[:, 1] * d)])
    return xy, float(np.sqrt((inv[0, 0] + inv[1, 1]) / 2))


def intersect_line_sets(normal: np.ndarray, offset: np.ndarray, sigma: np.ndarray, sets: np.ndarray):
    """Vectorised :func:`intersect_lines` for many corners.

    Parameters
    ----------
    normal : ndarray (E, 2), offset : ndarray (E,), sigma : ndarray (E,)
        The measured lines (NaN rows for edges without a line).
    sets : ndarray (C, 3) of int
        For each corner the indices of up to 3 lines, -1 where absent.

    Returns
    -------
    xy : ndarray (C, 2), sigma_px : ndarray (C,), ok : ndarray (C,) of bool
    """
    C = sets.shape[0]
    idx = np.where(sets >= 0, sets, 0)
    present = (sets >= 0) & np.isfinite(offset[idx])
    N = np.where(present[..., None], normal[idx], 0.0)
    w = np.where(present, 1.0 / np.maximum(np.nan_to_num(sigma[idx], nan=1.0), 1e-3) ** 2, 0.0)
    d = np.where(present, np.nan_to_num(offset[idx]), 0.0)
    a = (w * N[..., 0] ** 2).sum(1)
    b = (w * N[..., 0] * N[..., 1]).sum(1)
    c = (w * N[..., 1] ** 2).sum(1)
    det = a * c - b * b
    cross = np.abs(N[:, :, None, 0] * N[:, None, :, 1] - N[:, :, None, 1] * N[:, None, :, 0]).reshape(C, -1).max(1)
    ok = (present.sum(1) >= 2) & (cross >= np.sin(np.radians(10))) & (det > 0)
    det = np.where(ok, det, 1.0)
    bx, by = (w * N[..., 0] * d).sum(1), (w * N[..., 1] * d).sum(1)
    xy = np.stack([(c * bx - b * by) / det, (a * by - b * bx) / det], axis=1)
    sig = np.sqrt(np.maximum((a + c) / det / 2, 0))
    return xy, sig, ok
