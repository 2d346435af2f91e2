"""Exact area-coverage rasterisation of polygons.

Every pixel receives the exact area of the pixel square that each polygon covers (no
sampling, no snapping). Pixels crossed by a polygon's boundary ("edge cells") are computed
with the signed-area accumulation of font rasterisers: the boundary is split where it
crosses pixel-grid lines, each piece deposits ``dy * (area to its right inside its cell)``
in its cell and the rest of ``dy`` in the next cell, and a running sum along the row turns
these deposits into coverages. Pixels no boundary crosses are either fully inside or fully
outside, so a plain scan-line fill (``cv2.fillPoly``) sets them. For polygons with straight
edges the result is exact up to floating-point rounding (~1e-12).

Pixel centres are at integer coordinates (../shared/formats.md): pixel ``(x, y)`` is the
square ``[x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["EdgeCells", "edge_coverage", "paint_polygons"]

_FILL_SHIFT = 8  # fractional bits of the coordinates given to cv2.fillPoly


@dataclass(frozen=True)
class EdgeCells:
    """Exact coverage of the pixels that polygon boundaries cross, and of their neighbours.

    Attributes
    ----------
    rows, cols : ndarray (Q,) of int
        Pixel indices (y, x), each pixel once.
    values : ndarray (Q, C)
        Sum over polygons of (covered area of the pixel) x (polygon value), per channel.
    """

    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray


def _split_at_grid(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split segments a->b (N, 2) at every integer x and y line; returns piece ends (K, 2) each."""
    d = b - a
    ts = [np.zeros((a.shape[0], 1)), np.ones((a.shape[0], 1))]
    for axis in (0, 1):
        lo = np.floor(np.minimum(a[:, axis], b[:, axis]))
        n = (np.floor(np.maximum(a[:, axis], b[:, axis])) - lo).astype(np.int64)
        k_max = int(n.max(initial=0))
        if k_max == 0:
            continue
        k = np.arange(1, k_max + 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (lo[:, None] + k[None, :] - a[:, axis, None]) / d[:, axis, None]
        ts.append(np.where(k[None, :] <= n[:, None], t, 1.0))
    t = np.clip(np.sort(np.concatenate(ts, axis=1), axis=1), 0.0, 1.0)
    pts = a[:, None, :] + t[:, :, None] * d[:, None, :]
    return pts[:, :-1, :].reshape(-1, 2), pts[:, 1:, :].reshape(-1, 2)


def _segments(rings_px, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All ring segments in cell coordinates (a, b: (N, 2)) and their signed values (N, C)."""
    a_all, b_all, v_all = [], [], []
    for ring, v in zip(rings_px, values):
        # Cell coordinates: pixel (x, y) is the cell [x, x+1] x [y, y+1].
        a = np.asarray(ring, dtype=float).reshape(-1, 2) + 0.5
        if a.shape[0] < 3:
            continue
        b = np.roll(a, -1, axis=0)
        # Shoelace area (x right, y down): a ring whose left boundary runs downwards (+y)
        # has negative area and accumulates positive coverage; flip the other orientation.
        sign = -1.0 if float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1])) > 0 else 1.0
        a_all.append(a)
        b_all.append(b)
        v_all.append(np.broadcast_to(sign * v, (a.shape[0], v.shape[0])))
    if not a_all:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty((0, values.shape[1]))
    return np.concatenate(a_all), np.concatenate(b_all), np.concatenate(v_all)


def edge_coverage(rings_px, values, image_wh: tuple[int, int]) -> EdgeCells:
    """Exact area-weighted polygon values at every pixel a polygon boundary crosses.

    Parameters
    ----------
    rings_px : sequence of ndarray (M_i, 2)
        Closed polygons (the last vertex joins the first) in pixels, either orientation;
        they may extend beyond the image.
    values : array-like (n_rings, C)
        Value of each polygon per channel (e.g. R, G, B and 1 for the covered fraction).
    image_wh : (int, int)
        (width, height) of the image; cells outside it are not returned.
    """
    vals = np.asarray(values, dtype=float)
    vals = vals.reshape(len(rings_px), vals.shape[-1] if vals.ndim else 1)
    w, h = (int(v) for v in image_wh)
    a, b, wt = _segments(rings_px, vals)
    pa, pb, seg = _pieces(a, b, w, h)
    mid = 0.5 * (pa + pb)
    row = np.floor(mid[:, 1]).astype(np.int64)
    col = np.floor(mid[:, 0]).astype(np.int64)
    near = (row >= -1) & (row <= h) & (col >= -1) & (col <= w)
    cells = _with_neighbours(row[near], col[near], w, h)
    in_rows = (row >= 0) & (row < h)
    pa, pb, mid, row, col, seg = pa[in_rows], pb[in_rows], mid[in_rows], row[in_rows], col[in_rows], seg[in_rows]
    dy = pb[:, 1] - pa[:, 1]
    frac = mid[:, 0] - col
    # Pieces beyond the left/right border deposit all their dy in the border column, so
    # that every row's deposits still sum to zero and the running sum never leaks.
    outside = (col < 0) | (col >= w)
    frac[outside] = 0.0
    col = np.clip(col, 0, w)
    # cv2.fillPoly clamps spans lying beyond the left/right border onto the border
    # column: query both border pixels of every row the polygons reach.
    rows_spanned = np.unique(row)
    cells = np.union1d(cells, np.concatenate([rows_spanned * (w + 1), rows_spanned * (w + 1) + w - 1]))
    return _prefix_sums(row * (w + 1) + col, dy, frac, wt[seg], cells, w)


def _pieces(a: np.ndarray, b: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments near the image split at the pixel grid: piece ends (K, 2) x 2, segment index (K,)."""
    # Keep one row beyond each border: the fill may round a polygon ending there onto it.
    keep = (np.maximum(a[:, 1], b[:, 1]) > -1) & (np.minimum(a[:, 1], b[:, 1]) < h + 1)
    a, b, seg = a[keep].copy(), b[keep].copy(), np.flatnonzero(keep)
    if a.shape[0] == 0:
        return np.empty((0, 2)), np.empty((0, 2)), seg
    # Segments wholly left (right) of the image only matter through their dy: pin their x
    # to the image border instead of splitting them at every column line.
    for side, x_pin in ((np.maximum(a[:, 0], b[:, 0]) <= 0, 0.0),
                        (np.minimum(a[:, 0], b[:, 0]) >= w, float(w))):
        a[side, 0] = x_pin
        b[side, 0] = x_pin
    pa, pb = _split_at_grid(a, b)
    return pa, pb, np.repeat(seg, pa.shape[0] // a.shape[0])


def _with_neighbours(row: np.ndarray, col: np.ndarray, w: int, h: int) -> np.ndarray:
    """Flat indices (row*(w+1)+col), sorted and unique, of cells and their 8 neighbours.

    The scan-line fill may also set a pixel next to the boundary that the boundary does
    not cross; including the neighbours makes sure such pixels get their exact value too.
    """
    if row.size == 0:
        return np.empty(0, np.int64)
    r0, c0 = int(row.min()) - 1, int(col.min()) - 1
    mask = np.zeros((int(row.max()) - r0 + 2, int(col.max()) - c0 + 2), np.uint8)
    mask[row - r0, col - c0] = 1
    mask = cv2.dilate(mask, np.ones((3, 3), np.uint8))
    rr, cc = np.nonzero(mask)
    rr, cc = rr + r0, cc + c0
    ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
    return rr[ok].astype(np.int64) * (w + 1) + cc[ok]


def _prefix_sums(idx, dy, frac, wt, cells, w: int) -> EdgeCells:
    """Running sums of the deposits along each row, read at ``cells`` (flat row*(w+1)+col)."""
    pos = np.concatenate([idx, idx + 1, cells])
    uniq, inv = np.unique(pos, return_inverse=True)
    n = idx.shape[0]
    share = np.concatenate([dy * (1.0 - frac), dy * frac])
    wt2 = np.concatenate([wt, wt])
    out = np.empty((cells.shape[0], wt.shape[1]))
    for c in range(wt.shape[1]):
        dep = np.bincount(inv[: 2 * n], weights=wt2[:, c] * share, minlength=uniq.shape[0])
        out[:, c] = np.cumsum(dep)[inv[2 * n:]]
    return EdgeCells(cells // (w + 1), cells % (w + 1), out)


def paint_polygons(image: np.ndarray, rings_px, colours) -> None:
    """Paint non-overlapping polygons over an image with exact area coverage, in place.

    Each pixel becomes ``I (1 - sum_i a_i) + sum_i a_i colour_i`` with ``a_i`` the exact
    fraction of the pixel square covered by polygon i. Exact when the polygons do not
    overlap (they may share edges, as the visible faces of a convex body do) and the
    image under them is uniform within each pixel crossed by their boundaries.

    Parameters
    ----------
    image : ndarray (H, W, C), float32 or float64, C <= 4
    rings_px : sequence of ndarray (M_i, 2)
        Closed polygons in pixels.
    colours : array-like (n_rings, C)
    """
    h, w, n_ch = image.shape
    cols_arr = np.asarray(colours, dtype=float).reshape(len(rings_px), n_ch)
    values = np.concatenate([cols_arr, np.ones((len(rings_px), 1))], axis=1)
    edge = edge_coverage(rings_px, values, (w, h))
    under = image[edge.rows, edge.cols].astype(float)
    for ring, colour in zip(rings_px, cols_arr):
        ring = np.asarray(ring, dtype=float).reshape(-1, 2)
        if ring.shape[0] < 3:
            continue
        pts = np.round(ring * (1 << _FILL_SHIFT)).astype(np.int32).reshape(1, -1, 2)
        cv2.fillPoly(image, pts, tuple(float(c) for c in colour), lineType=cv2.LINE_8, shift=_FILL_SHIFT)
    alpha = np.clip(edge.values[:, -1:], 0.0, 1.0)
    image[edge.rows, edge.cols] = under * (1.0 - alpha) + edge.values[:, :-1]
