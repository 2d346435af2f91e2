"""Unaided detection of a vessel's ArUco/AprilTag marker targets (OpenCV 5's object API).

A marker names itself (dictionary + id), so unlike a symmetric cube it needs no labelling:
each detected marker that belongs to the vessel gives its four corners ``"0".."3"``
(OpenCV's order). The corners found here are pixel-level (OpenCV's contour corners, with
its sub-pixel option); they serve as the tracker's seed, which then measures the black
square's four edges to sub-pixel like a cuboid's (edge points, line fits, intersections).

All the vessel's markers are fitted jointly as one rigid body; a marker whose corners do
not fit the others (a marker of the same dictionary and id elsewhere in the picture, a
misdetection) is dropped, and detection fails with a message naming what was found when
fewer than ``min_markers`` remain.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import PoseError, TrackingError
from ..targets import Target, Vessel
from .camera import CameraModel
from .pose import SolverConfig, solve_pose

__all__ = ["MarkerDetectConfig", "MarkerDetection", "detect_markers", "marker_dictionary"]


@dataclass(frozen=True)
class MarkerDetectConfig:
    """Marker detection parameters.

    Attributes
    ----------
    min_markers : int
        Fewest of the vessel's markers that must be found (one marker's 4 coplanar corners
        give a pose, but two or more make it unambiguous and far better conditioned).
    max_rms_px : float
        Joint fit residual above which the worst marker is dropped.
    """

    min_markers: int = 2
    max_rms_px: float = 2.0


@dataclass(frozen=True)
class MarkerDetection:
    """The vessel's markers found in one frame.

    Attributes
    ----------
    targets : dict of str -> dict of str -> ndarray (2,)
        ``{target: {corner: xy_px}}``, raw pixels (a tracker seed).
    T_cam_from_vessel : ndarray (4, 4)
        The joint fit's pose, metres.
    rms_px : float
        Its reprojection RMS, pixels.
    """

    targets: dict
    T_cam_from_vessel: np.ndarray
    rms_px: float


def marker_dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV's predefined dictionary ``name`` (``DICT_4X4_50``, ``DICT_APRILTAG_36h11``, ...)."""
    code = getattr(cv2.aruco, str(name), None)
    if not str(name).startswith("DICT_") or not isinstance(code, int):
        raise TrackingError(f"unknown marker dictionary {name!r}: use an OpenCV name such as "
                            "DICT_4X4_50, DICT_6X6_250 or DICT_APRILTAG_36h11")
    return cv2.aruco.getPredefinedDictionary(code)


def _grey(image: np.ndarray) -> np.ndarray:
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def _found(grey: np.ndarray, markers: list[Target]) -> dict[str, np.ndarray]:
    """Corners (4, 2) of each of ``markers`` seen in ``grey``, by target name."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    out: dict[str, np.ndarray] = {}
    for dictionary in sorted({t.dictionary for t in markers}):
        detector = cv2.aruco.ArucoDetector(marker_dictionary(dictionary), params)
        corners, ids, _ = detector.detectMarkers(grey)
        if ids is None:
            continue
        by_id = {t.marker_id: t for t in markers if t.dictionary == dictionary}
        seen: dict[int, int] = {}
        for c, i in zip(corners, ids.ravel()):
            seen[int(i)] = seen.get(int(i), 0) + 1
            if int(i) in by_id:
                out[by_id[int(i)].name] = np.asarray(c, dtype=float).reshape(4, 2)
        for i, count in seen.items():
            if i in by_id and count > 1:
                # Two markers with the vessel's id: which one is on the vessel is unknown.
                out.pop(by_id[i].name, None)
    return out


def _fit(found: dict[str, np.ndarray], vessel: Vessel, camera: CameraModel):
    names = sorted(found)
    X = np.array([vessel.target(n).points_m[str(k)] for n in names for k in range(4)])
    uv = np.concatenate([found[n] for n in names])
    est = solve_pose(X, uv, camera, SolverConfig(method="sqpnp", refine=True))
    res = np.asarray(est.residuals_px, dtype=float).reshape(len(names), 4)
    return est, names, np.sqrt((res**2).mean(axis=1))


def detect_markers(image: np.ndarray, camera: CameraModel, vessel: Vessel,
                   config: MarkerDetectConfig = MarkerDetectConfig()) -> MarkerDetection:
    """Find the vessel's ``aruco`` targets in ``image`` (grey or BGR uint8).

    Raises
    ------
    TrackingError
        The vessel has no marker target, or fewer than ``config.min_markers`` of its markers
        were found and agree on one rigid pose; the message names what was found.
    """
    markers = [t for t in vessel.targets if t.kind == "aruco"]
    if not markers:
        raise TrackingError(f"vessel {vessel.name!r} has no aruco target to detect")
    need = min(config.min_markers, len(markers))
    found = _found(_grey(image), markers)
    wanted = ", ".join(f"{t.name} ({t.dictionary} id {t.marker_id})" for t in markers)
    while len(found) >= need:
        try:
            est, names, rms = _fit(found, vessel, camera)
        except PoseError as err:
            raise TrackingError(f"the markers found ({', '.join(sorted(found))}) give no pose: {err}") from err
        total = float(np.sqrt(np.mean(rms**2)))
        if total <= config.max_rms_px:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = est.R, est.t
            targets = {n: {str(k): found[n][k] for k in range(4)} for n in names}
            return MarkerDetection(targets, T, total)
        if len(found) == need:
            break
        found.pop(names[int(np.argmax(rms))])
    raise TrackingError(
        f"found {len(found)} of the vessel's markers that agree on one pose"
        f"{' (' + ', '.join(sorted(found)) + ')' if found else ''}; need {need}. Looked for: {wanted}. "
        "Check that the markers are in view, lit and not mirrored, and that vessel.json gives "
        "their dictionary, id, size and placement")
