"""ArUco markers as scene bodies: a white plate with the marker's black cells on it.

The renderer draws convex bodies, so a marker is a thin white plate (layer 1) and one very
thin black slab per run of black cells in a row (layer 2, drawn over the plate). The slabs'
top faces lie exactly in the marker plane (z = 0 of the marker frame), so the black
square's outer corners are the target's points ``"0".."3"`` (OpenCV's order: top-left,
top-right, bottom-right, bottom-left seen from the front, marker frame x right, y up, z
out of the marker); the plate's face sits a hair below that plane.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..motion.rotations import matrix_from_rpy
from ..targets import Target, aruco_corners
from .scene import Body

__all__ = ["marker_bits", "marker_target", "marker_bodies"]

#: Depth of the black slabs (their sides are seen edge-on: keep them negligible), metres.
_SLAB_M = 5e-5
_PLATE_M = 3e-3
_BLACK = (0.04, 0.04, 0.04)
_WHITE = (0.90, 0.90, 0.88)


def marker_bits(dictionary: str, marker_id: int) -> np.ndarray:
    """The marker's cells (n, n) of bool, True = black, border included (row 0 = top)."""
    code = getattr(cv2.aruco, dictionary, None)
    if not isinstance(code, int) or not dictionary.startswith("DICT_"):
        raise ValueError(f"unknown ArUco dictionary {dictionary!r} (e.g. DICT_4X4_50)")
    d = cv2.aruco.getPredefinedDictionary(code)
    n = d.markerSize + 2
    return d.generateImageMarker(int(marker_id), n) < 128


def marker_target(name: str, dictionary: str, marker_id: int, size_m: float,
                  position_m, rpy_deg) -> Target:
    """An ``aruco`` target: marker edge ``size_m`` (the black square), centre ``position_m``."""
    return Target(name, "aruco", aruco_corners(size_m, position_m, rpy_deg),
                  size_m=np.array([size_m, size_m, 0.0]), position_m=np.asarray(position_m, float),
                  rpy_deg=np.asarray(rpy_deg, float), dictionary=dictionary, marker_id=int(marker_id))


def _box(name: str, x: tuple[float, float], y: tuple[float, float], z: tuple[float, float],
         R: np.ndarray, p: np.ndarray, albedo, layer: int) -> Body:
    local = np.array([(x[i], y[j], z[k]) for k in (0, 1) for j in (0, 1) for i in (0, 1)])
    V = local @ R.T + p
    # Vertex index = i + 2 j + 4 k; faces counter-clockwise seen from outside.
    faces = ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))
    return Body(name, V, faces, albedo, layer=layer)


def marker_bodies(target: Target, margin_cells: float = 1.5) -> tuple[Body, ...]:
    """The bodies that draw ``target`` (an ``aruco`` target): plate + black cell runs.

    ``margin_cells``: white quiet zone around the black square, in cells (OpenCV needs >= 1).
    """
    if target.kind != "aruco":
        raise ValueError(f"target {target.name!r} is a {target.kind!r}, not an aruco marker")
    bits = marker_bits(target.dictionary, target.marker_id)
    n = bits.shape[0]
    s = float(target.size_m[0])
    cell = s / n
    R = matrix_from_rpy(np.radians(target.rpy_deg))
    p = np.asarray(target.position_m, dtype=float)
    half = s / 2 + margin_cells * cell
    bodies = [_box(f"{target.name}_plate", (-half, half), (-half, half), (-_PLATE_M, -_SLAB_M),
                   R, p, _WHITE, layer=1)]
    for k, (r0, c0, r1, c1) in enumerate(_black_rectangles(bits)):
        x = (-s / 2 + c0 * cell, -s / 2 + c1 * cell)
        y = (s / 2 - r1 * cell, s / 2 - r0 * cell)
        bodies.append(_box(f"{target.name}_black{k}", x, y, (-_SLAB_M, 0.0), R, p, _BLACK, layer=2))
    return tuple(bodies)


def _black_rectangles(bits: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Black cells as few rectangles (row0, col0, row1, col1), ends exclusive.

    The border is four rectangles whose outer sides run unbroken (adjacent polygons leave a
    faint anti-aliasing seam, which must not cross the edges the tracker measures); the
    inner cells are row runs merged downwards while the next row has the same run.
    """
    n = bits.shape[0]
    rects = [(0, 0, 1, n), (n - 1, 0, n, n), (1, 0, n - 1, 1), (1, n - 1, n - 1, n)]
    open_runs: dict[tuple[int, int], int] = {}
    for row in range(1, n):
        runs = set()
        if row < n - 1:
            col = 1
            while col < n - 1:
                if bits[row, col]:
                    end = col
                    while end < n - 1 and bits[row, end]:
                        end += 1
                    runs.add((col, end))
                    col = end
                else:
                    col += 1
        for run in [r for r in open_runs if r not in runs]:
            rects.append((open_runs.pop(run), run[0], row, run[1]))
        for run in runs:
            open_runs.setdefault(run, row)
    return rects
