"""Edge points beside a face seen nearly edge-on: two blurred steps fitted to the pixels.

A face turned towards the camera by too little to be measured is still in the image, as a
sliver a few pixels wide along its visible neighbours' edges
(:attr:`~vesselmotion.vision.cuboid.CuboidView.crowding`). Its far edge lies inside the
centroid window of :func:`~vesselmotion.vision.edges.measure_edges` and pulls an edge point
beside it by up to a few pixels. Where the two edges run parallel, the edge point comes from
a model of both steps fitted to the pixels of a strip across them instead
(:func:`two_step_offsets`); where they do not (near the sliver's corners) the point is
skipped (:func:`crowding_separation`).

Coordinates: raw pixels (formats.md: the origin at the centre of the top-left pixel).
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr

from .camera import CameraModel

__all__ = ["MAX_ANGLE_DEG", "MIN_SEP_PX", "crowding_separation", "two_step_offsets", "pixel_step"]

#: Beside a sliver: the crowding edge must run within this angle of the measured one for a
#: two-step fit, and lie at least MIN_SEP_PX from it (closer, the steps merge).
MAX_ANGLE_DEG = 30.0
MIN_SEP_PX = 1.2


def crowding_separation(camera: CameraModel, xy: np.ndarray, normal: np.ndarray, segments_cam_m,
                        clearance_px: float) -> np.ndarray:
    """Per sample (M,): NaN where it lies ``clearance_px`` or more from every crowding segment;
    else the signed distance (px, along its normal) to the nearest crowding segment that runs
    nearly parallel to it (within MAX_ANGLE_DEG) at least MIN_SEP_PX away; +inf where there
    is none (the sample is to be skipped)."""
    ends = _chords_px(camera, segments_cam_m)
    clear = _clear_of_chords(xy, ends, clearance_px)
    out = np.full(len(xy), np.nan)
    if clear.all():
        return out
    a, d = ends[:, 0], ends[:, 1] - ends[:, 0]
    length = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    m = np.stack([-d[:, 1], d[:, 0]], axis=1) / length[:, None]  # unit normals of the crowding chords
    p, n = xy[~clear], normal[~clear]
    mn = n @ m.T  # (K, C): cos of the angle between the two normals
    parallel = np.abs(mn) >= np.cos(np.radians(MAX_ANGLE_DEG))
    s = ((a[None] - p[:, None]) * m[None]).sum(2) / np.where(parallel, mn, 1.0)  # along the sample's normal
    hit = p[:, None] + s[..., None] * n[:, None]
    t = ((hit - a[None]) * d[None]).sum(2) / (length**2)[None]
    ok = parallel & (t >= 0) & (t <= 1) & (np.abs(s) >= MIN_SEP_PX) & (np.abs(s) <= clearance_px)
    near = np.where(ok, np.abs(s), np.inf)
    j = np.argmin(near, axis=1)
    rows = np.arange(len(p))
    out[~clear] = np.where(ok[rows, j], s[rows, j], np.inf)
    return out


#: Margin (px) of the two-step fit's profile beyond the search radius on the face's side and
#: beyond the far step; half-width (px) of the strip of pixels along the edge that it uses.
_MARGIN_PX = 3.0
_HALF_ALONG_PX = 1.0


def two_step_offsets(image, xy, normal, sep, radius_px: float, polarity):
    """Edge positions beside a sliver: a model of two blurred steps fitted to the pixels.

    The profile across a measured edge at ``xy`` (along ``normal``) also holds, ``sep`` px
    away, the far edge of a face seen nearly edge-on, too close for the centroid window to
    keep clear of (2.5-4 px: the window reaches +-3 px). Both are straight steps of the same
    blur, so the pixels of a strip across the edge (``_HALF_ALONG_PX`` either side of the
    sample, each at its own distance ``u`` along the normal) are modelled as
    ``a + b E(u - x1) + c E(u - x2)``: ``E`` is a straight step blurred by a Gaussian of
    width ``s`` and integrated over the pixel (a square, whose footprint across an edge at
    angle theta is a box of width |cos theta| convolved with one of |sin theta|:
    :func:`pixel_step`); the pixels themselves are fitted, not an interpolated profile.

    Least squares over ``u`` in ``[-radius - 3, sep + radius + 3]``, the linear ``a, b, c``
    solved exactly at every step:

    1. a grid of ``x1`` (every pixel within the radius, the steps ``sep`` apart), then of
       ``s`` (refined by a parabola); ``s`` is then the median of all profiles' (one blur
       per image). Both grids stand a Gaussian in for the pixel's footprint;
    2. Gauss-Newton on ``x1, x2`` with the exact model;
    3. the blur and the positions once more, finer.

    ``x1`` is the edge point. Valid where the near step has the expected ``polarity`` (when
    known) and the steps stay at least MIN_SEP_PX apart within the radius. On an exactly
    rendered sliver 2-4 px wide (tests/vision/test_edges.py) the fitted edge is within
    0.01 px at every pixel phase tried, where the centroid is pulled 0.2-2.3 px.

    Returns (offset_px, strength, sign, valid), as the centroid's profile search does in
    :mod:`~vesselmotion.vision.edges`; ``strength`` is the fitted near step's peak gradient,
    about ``|b| / (sqrt(s^2 + 1/12) sqrt(2 pi))``.
    """
    flip = np.where(sep < 0, -1.0, 1.0)
    n = normal * flip[:, None]  # the crowding edge lies on the +u side
    dist = np.abs(sep)
    u, val = _strip_pixels(image, xy, n, radius_px + _MARGIN_PX,
                           dist + radius_px + _MARGIN_PX, _HALF_ALONG_PX)
    w = np.isfinite(u).astype(float)
    u = np.nan_to_num(u)
    model = _Steps(u, val, w, n)
    x = _grid_start(model, dist, radius_px)
    M = len(xy)
    blur = np.full(M, _common_blur(model, x, np.log(_BLURS), rough=True))
    x = model.refine(x, blur)
    # Once more, finer, about the fitted positions.
    blur = np.full(M, _common_blur(model, x, np.log(blur[0]) + np.log(1.12) * np.arange(-1, 2)))
    x = model.refine(x, blur, iterations=2)
    coef, _ = model.linear(x, blur)
    b = coef[:, 1]
    x1, x2 = x[:, 0], x[:, 1]
    sign_near = np.sign(b) * flip
    pol = np.asarray(polarity, dtype=float)
    valid = (np.isfinite(x1) & (np.abs(x1) <= radius_px) & (x2 - x1 >= MIN_SEP_PX)
             & ((pol == 0) | (sign_near == pol)) & (np.abs(b) > 0) & (w.sum(1) >= 8))
    strength = np.abs(b) / (np.sqrt(blur**2 + 1 / 12) * np.sqrt(2 * np.pi))
    return flip * np.nan_to_num(x1), np.maximum(strength, 1e-3), np.where(pol != 0, pol, sign_near), valid


def _grid_start(model, dist: np.ndarray, radius_px: float) -> np.ndarray:
    """Start positions (M, 2): the best ``x1`` of a 1 px grid within the radius, the far step
    ``dist`` beyond it (blur 0.7 px, the footprint approximated)."""
    M = len(dist)
    best, x1, s0 = np.full(M, np.inf), np.zeros(M), np.full(M, 0.7)
    for g in np.arange(-np.floor(radius_px), np.floor(radius_px) + 1e-6, 1.0):
        sse = model.linear(np.column_stack([np.full(M, g), g + dist]), s0, rough=True)[1]
        better = sse < best
        best[better], x1[better] = sse[better], g
    return np.column_stack([x1, x1 + dist])


def _common_blur(model, x, log_nodes, rough: bool = False) -> float:
    """The blur (px) shared by all profiles: each profile's SSE at blurs ``exp(log_nodes)``
    (evenly spaced), a parabola through its best node and the neighbours, the median."""
    M = len(x)
    sse = np.array([model.linear(x, np.full(M, np.exp(g)), rough)[1] for g in log_nodes])  # (nodes, M)
    j = np.clip(np.argmin(sse, axis=0), 1, len(log_nodes) - 2)
    rows = np.arange(M)
    lo, mid, hi = sse[j - 1, rows], sse[j, rows], sse[j + 1, rows]
    h = log_nodes[1] - log_nodes[0]
    curv = lo - 2 * mid + hi
    shift = np.where(curv > 0, 0.5 * h * (lo - hi) / np.maximum(curv, 1e-12), 0.0)
    return float(np.exp(np.median(log_nodes[j] + np.clip(shift, -h, h))))


def _strip_pixels(image, xy, n, behind_px: float, ahead_px: np.ndarray, half_along_px: float):
    """The pixels of a strip across each sample's edge: their distances ``u`` along ``n`` (M, K),
    NaN in the padding, and values (M, K); ``u`` in ``[-behind_px, ahead_px]``, the along-edge
    distance within ``half_along_px``."""
    R = int(np.ceil(max(behind_px, float(np.max(ahead_px))))) + 1
    k = np.arange(-R, R + 1)
    oy, ox = np.meshgrid(k, k, indexing="ij")
    base = np.round(xy).astype(int)
    px = base[:, None, 0] + ox.reshape(1, -1)
    py = base[:, None, 1] + oy.reshape(1, -1)
    dx, dy = px - xy[:, 0:1], py - xy[:, 1:2]
    u = dx * n[:, 0:1] + dy * n[:, 1:2]
    v = -dx * n[:, 1:2] + dy * n[:, 0:1]
    h, w_img = image.shape[:2]
    inside = (px >= 0) & (py >= 0) & (px < w_img) & (py < h)
    sel = inside & (np.abs(v) <= half_along_px) & (u >= -behind_px) & (u <= ahead_px[:, None])
    K = int(sel.sum(1).max())
    order = np.argsort(~sel, axis=1, kind="stable")[:, :K]
    rows = np.arange(len(xy))[:, None]
    keep = sel[rows, order]
    uu = np.where(keep, u[rows, order], np.nan)
    vals = image[np.clip(py[rows, order], 0, h - 1), np.clip(px[rows, order], 0, w_img - 1)].astype(float)
    return uu, np.where(keep, vals, 0.0)


#: Blurs (px) tried for the two-step fit's common blur.
_BLURS = tuple(0.45 * 1.4 ** np.arange(5))  # 0.45 .. 1.73, evenly in log
_INV_SQRT2PI = 1.0 / np.sqrt(2 * np.pi)


def _trapezoid(fa, fb):
    """Break points and signs of a box of width fa convolved with one of width fb."""
    return (((fa + fb) / 2, 1.0), ((fa - fb) / 2, -1.0), ((fb - fa) / 2, -1.0), (-(fa + fb) / 2, 1.0))


def pixel_step(d, s, fa, fb):
    """A unit step at 0 blurred by a Gaussian (sigma ``s``) and integrated over a pixel whose
    footprint across the edge is a box of width ``fa`` convolved with one of width ``fb``,
    at distance ``d`` (all px; arrays broadcast). Closed form: the second antiderivative of
    the normal distribution function, ``H(z) = ((z^2 + 1) Phi(z) + z phi(z)) / 2``, taken
    at the trapezoid's four break points."""
    out = 0.0
    for c, e in _trapezoid(fa, fb):
        z = (d + c) / s
        out = out + e * 0.5 * ((z * z + 1) * ndtr(z) + z * np.exp(-0.5 * z * z) * _INV_SQRT2PI)
    return out * s * s / (fa * fb)


def pixel_step_slope(d, s, fa, fb):
    """d/dd of :func:`pixel_step`: the first antiderivative ``G(z) = z Phi(z) + phi(z)`` at
    the same break points."""
    out = 0.0
    for c, e in _trapezoid(fa, fb):
        z = (d + c) / s
        out = out + e * (z * ndtr(z) + np.exp(-0.5 * z * z) * _INV_SQRT2PI)
    return out * s / (fa * fb)


class _Steps:
    """Least squares of ``a + sum_j b_j E(u - x_j)`` (k parallel steps of one blur ``s``) to
    pixels (u, value, weight) per row: :func:`pixel_step` steps for pixels whose footprint
    lies across ``normal`` (M, 2); the levels are solved exactly."""

    def __init__(self, u, val, w, normal):
        self.u, self.sq = u, np.sqrt(w)
        self.y = val * self.sq
        self.fa = np.abs(normal[:, 0:1]).clip(0.05, 1.0)
        self.fb = np.abs(normal[:, 1:2]).clip(0.05, 1.0)

    def _levels(self, B):
        """Least-squares levels (M, k) for the weighted basis B (M, K, k), and the residuals."""
        Bt = B.transpose(0, 2, 1)
        A = Bt @ B + 1e-9 * np.eye(B.shape[2])
        coef = np.linalg.solve(A, Bt @ self.y[..., None])[..., 0]
        return coef, self.y - (B @ coef[..., None])[..., 0]

    def _basis(self, x, s, rough: bool = False):
        if rough:  # the pixel's footprint as a Gaussian of the same variance: 8 x cheaper
            s_eff = np.sqrt(s[:, None] ** 2 + (self.fa**2 + self.fb**2) / 12)
            steps = [ndtr((self.u - x[:, j:j + 1]) / s_eff) for j in range(x.shape[1])]
        else:
            steps = [pixel_step(self.u - x[:, j:j + 1], s[:, None], self.fa, self.fb) for j in range(x.shape[1])]
        return np.stack([np.ones_like(self.u)] + steps, axis=2) * self.sq[..., None]

    def linear(self, x, s, rough: bool = False):
        """The least-squares levels (M, 1 + k) for positions x (M, k) and blur s (M,), and the
        SSE; ``rough``: with the pixel's footprint approximated (for the grid searches)."""
        coef, r = self._levels(self._basis(x, s, rough))
        return coef, (r * r).sum(1)

    def refine(self, x, s, iterations: int = 4, max_step_px: float = 0.5):
        """Gauss-Newton on the positions, the levels re-solved at every step (Kaufman's
        approximation of variable projection: the levels' own change is left out of the
        Jacobian); a row whose step does not lower its SSE keeps its positions and takes
        half the step next time."""
        x = x.copy()
        coef, r = self._levels(self._basis(x, s))
        sse = (r * r).sum(1)
        scale = np.ones(len(x))
        for _ in range(iterations):
            # d(residual)/d(x_j) = +b_j E'(u - x_j): the model falls as a step moves away.
            J = np.stack([coef[:, j + 1:j + 2] * pixel_step_slope(self.u - x[:, j:j + 1], s[:, None], self.fa,
                                                                   self.fb) * self.sq
                          for j in range(x.shape[1])], axis=2)
            Jt = J.transpose(0, 2, 1)
            step = -np.linalg.solve(Jt @ J + 1e-9 * np.eye(x.shape[1]), Jt @ r[..., None])[..., 0]
            trial = x + scale[:, None] * np.clip(step, -max_step_px, max_step_px)
            tcoef, tr = self._levels(self._basis(trial, s))
            tsse = (tr * tr).sum(1)
            better = tsse < sse
            x[better], coef[better], r[better], sse[better] = trial[better], tcoef[better], tr[better], tsse[better]
            scale = np.where(better, 1.0, 0.5 * scale)
        return x


def _chords_px(camera: CameraModel, segments_cam_m) -> np.ndarray:
    """The segments' projected end points (C, 2, 2), raw px."""
    return camera.project(np.asarray(segments_cam_m, dtype=float).reshape(-1, 3)).reshape(-1, 2, 2)


def _clear_of_chords(xy: np.ndarray, ends: np.ndarray, clearance_px: float) -> np.ndarray:
    """(M,) bool: the points ``xy`` (raw px) lie at least ``clearance_px`` from every chord
    ``ends`` (C, 2, 2) raw px."""
    a, d = ends[:, 0], ends[:, 1] - ends[:, 0]
    rel = xy[:, None, :] - a[None]
    t = np.clip((rel * d[None]).sum(2) / np.maximum((d * d).sum(1), 1e-12)[None], 0.0, 1.0)
    dist = np.linalg.norm(rel - t[..., None] * d[None], axis=2)
    return dist.min(axis=1) >= clearance_px
