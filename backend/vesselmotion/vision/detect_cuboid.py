"""Finding a vessel's cuboid targets in a frame without a seed, and naming their corners.

The source study's detector, automated. Its output seeds :class:`~.tracker.VesselTracker`
(``initialise(image, detection.targets)``). Per frame:

1. **Region of interest**: the whole image, a given crop ``roi_xywh``, or the box around
   the cuboid targets projected with a predicted pose (re-acquisition), plus a margin.
2. **Faces**: grey image -> Gaussian smoothing -> gradient magnitude -> threshold. The
   threshold is on the gradient, adaptive to the image (``edge_noise_factor`` x the median
   gradient, at least ``edge_floor``), not on the intensity: a painted cube's faces differ
   from each other and from the deck by steps of 25 DN or more even at contrast 0.6, while
   an Otsu or fixed intensity threshold drops the shaded face when the light changes. The
   low-gradient pixels are eroded once (cutting thin bridges) and split into
   4-connected components: the visible faces of a cube are separate components because
   the step between two faces is an edge. Components are kept when their area, convexity
   (area / convex hull area) and shape fit a face: small bright blobs (glints) fail the
   area test, the water and the deck the size and shape tests.
3. **Face polygons**: of the sides of the component's simplified convex hull
   (``approxPolyDP``), the 4 whose lines enclose it in the smallest convex quadrilateral
   are pushed out to where the edge band began and then measured to sub-pixel by
   :func:`~.edges.measure_edges` (gradient peaks across the edge, lines fitted after
   undistortion); the face's corners are the intersections of adjacent lines. A corner is
   *hidden* when an occluder cut it off the hull (its two sides are not neighbours there)
   or when the gradient along its edges fades before reaching it: it is extrapolated for
   the grouping and labelling but never fitted or reported.
4. **Cube candidates**: faces sharing an edge (two corners within ``merge_px``, traversed
   in opposite directions) are grouped: three mutually adjacent faces with a common corner
   (top + 2 sides: 7 corners) or two adjacent faces not in such a triple (6 corners). Each
   corner of a candidate is the least-squares intersection of all its faces' lines.
5. **Identity**: the candidates' labellings are enumerated (:mod:`.labelling`: rotations
   of the cube with "+z up") and resolved jointly with the vessel's declared target
   positions by one rigid fit per hypothesis (:mod:`.identity`); an ambiguous labelling is
   refused with a :class:`~vesselmotion.errors.TrackingError` naming the viewing side that
   would decide (give a seed or ``LabellingConfig.viewing_side``).

Limits (each ends in a refusal, never in a wrong answer): two faces of equal brightness merge
into one region that is no quadrilateral; a face narrower than ~10 px (seen almost edge-on,
or a steep view) has no interior and is missed, leaving a 2-face or no candidate; the camera
must be upright (``LabellingConfig.max_tilt_deg``). The study's two identical cubes at one
deck height are symmetric under a half turn of the vessel, so its set-up needs one word of
``viewing_side`` (e.g. "starboard") unless a seed is given (see :mod:`.identity`).

Coordinates: raw pixels of the full image (formats.md), whatever the region of interest.
Cost: one pass of smoothing, gradient and connected components over the region, then one
SQPnP+LM fit per hypothesis (~0.3 ms each; 32 for the study's scene, 80 when the bridge
block adds three face pairs). Measured on the busy 2-core machine: 50-150 ms per 1080p
frame of the study's scene, 35-95 ms at 720p; less with a region of interest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import TrackingError
from ..targets import Vessel
from .camera import CameraModel
from .cuboid_faces import FaceConfig, find_cube_candidates
from .identity import resolve_labelling
from .labelling import LabellingConfig, enumerate_labellings

__all__ = ["DetectConfig", "Detection", "detect_vessel", "FaceConfig", "LabellingConfig"]


@dataclass(frozen=True)
class DetectConfig:
    """Detector parameters.

    Attributes
    ----------
    roi_xywh : (x, y, w, h) or None
        Crop to search in, raw pixels (e.g. the camera's configured crop); None = the
        whole image. Ignored when a predicted pose is given.
    roi_margin_px : float
        Margin around the targets projected with a predicted pose, pixels.
    faces : FaceConfig
        How faces are found and measured.
    labelling : LabellingConfig
        How corners are named (tilt, RMS limits, ratio test, ``viewing_side``).
    """

    roi_xywh: tuple[int, int, int, int] | None = None
    roi_margin_px: float = 80.0
    faces: FaceConfig = field(default_factory=FaceConfig)
    labelling: LabellingConfig = field(default_factory=LabellingConfig)

    def __post_init__(self) -> None:
        if self.roi_xywh is not None:
            roi = tuple(int(v) for v in self.roi_xywh)
            if len(roi) != 4 or roi[2] <= 0 or roi[3] <= 0:
                raise ValueError(f"roi_xywh must be (x, y, w, h) with w, h > 0, got {self.roi_xywh}")
            object.__setattr__(self, "roi_xywh", roi)
        if not self.roi_margin_px >= 0:
            raise ValueError(f"roi_margin_px must be >= 0, got {self.roi_margin_px}")


@dataclass(frozen=True)
class Detection:
    """The vessel's cuboid targets found in one frame.

    Attributes
    ----------
    targets : dict of str -> dict of str -> ndarray (2,)
        ``{target: {corner: xy_px}}``, raw pixels; only corners seen in the image (a
        tracker seed, ``VesselTracker.initialise(image, targets)``).
    rms_px : float
        Reprojection RMS of the joint rigid fit over those corners, pixels.
    T_cam_from_vessel : ndarray (4, 4)
        The joint fit's pose (metres).
    runner_up_ratio : float
        Runner-up labelling's RMS / best RMS (floored); inf when no other labelling fits.
    candidates_considered : int
        Cube candidates (grouped faces) found in the region of interest.
    hypotheses_considered : int
        Joint rigid fits evaluated.
    """

    targets: dict
    rms_px: float
    T_cam_from_vessel: np.ndarray
    runner_up_ratio: float
    candidates_considered: int
    hypotheses_considered: int = 0

    def __post_init__(self) -> None:
        T = np.asarray(self.T_cam_from_vessel, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"T_cam_from_vessel must have shape (4, 4), got {T.shape}")
        if not self.targets:
            raise ValueError("a detection names at least one target")
        for tname, pts in self.targets.items():
            for pname, xy in pts.items():
                if np.asarray(xy).shape != (2,):
                    raise ValueError(f"{tname}.{pname} must be (x, y) pixels, got shape {np.shape(xy)}")
        T.setflags(write=False)
        object.__setattr__(self, "T_cam_from_vessel", T)


def detect_vessel(image: np.ndarray, camera: CameraModel, vessel: Vessel,
                  config: DetectConfig = DetectConfig(), *, predicted_T_cam_from_vessel=None) -> Detection:
    """Find and label the vessel's cuboid targets in ``image`` (module docstring).

    Parameters
    ----------
    image : ndarray (H, W) uint8 grey, or (H, W, 3) uint8 BGR
    camera : CameraModel
    vessel : Vessel
        Its ``cuboid`` targets are searched; other targets are ignored.
    config : DetectConfig
    predicted_T_cam_from_vessel : ndarray (4, 4), optional
        Search only around the cuboid targets projected with this pose.

    Raises
    ------
    TrackingError
        The vessel has no cuboid target, no cube was found, no labelling fits, or the
        labelling is ambiguous; the message names what was found.
    """
    cuboids = [t for t in vessel.targets if t.kind == "cuboid"]
    if not cuboids:
        raise TrackingError(f"vessel {vessel.name!r} has no cuboid target to detect")
    grey = _grey(image)
    x0, y0, x1, y1 = _roi(grey.shape, camera, cuboids, config, predicted_T_cam_from_vessel)
    found = find_cube_candidates(grey, camera, (x0, y0, x1, y1), config.faces)
    candidates = list(found.candidates)
    labels = [enumerate_labellings(c, config.labelling.max_tilt_deg) for c in candidates]
    usable = [i for i, labs in enumerate(labels) if labs]
    if not usable:
        raise TrackingError(
            f"no cube found in the region {x0},{y0} {x1 - x0}x{y1 - y0} px: {found.n_regions} face-like "
            f"regions, {found.n_faces} measured faces, {len(candidates)} groups of 2-3 faces sharing "
            f"edges, {len(candidates) - len(usable)} of them not upright; check the region of interest "
            "and the lighting, or give a seed")
    kept = [candidates[i] for i in usable]
    res = resolve_labelling(kept, [labels[i] for i in usable], camera, cuboids, config.labelling)
    best = res.best
    targets: dict[str, dict[str, np.ndarray]] = {}
    for tname, corner, ci, k in best.points:  # the fitted corners (outliers were dropped)
        targets.setdefault(tname, {})[corner] = kept[ci].xy_px[k].copy()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = best.R, best.t
    return Detection(targets, best.rms_px, T, res.runner_up_ratio, len(usable), res.hypotheses_considered)


def _grey(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise ValueError(f"image must be (H, W) or (H, W, 3) uint8, got {img.shape} {img.dtype}")
    return img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)


def _roi(shape, camera: CameraModel, cuboids, config: DetectConfig, T_pred) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of the region searched, inside the image."""
    h, w = shape
    if T_pred is not None:
        T = np.asarray(T_pred, dtype=float).reshape(4, 4)
        P = np.concatenate([t.points_array() for t in cuboids])
        xy = camera.project_pose(P, T[:3, :3], T[:3, 3])
        m = config.roi_margin_px
        box = (xy[:, 0].min() - m, xy[:, 1].min() - m, xy[:, 0].max() + m, xy[:, 1].max() + m)
    elif config.roi_xywh is not None:
        x, y, rw, rh = config.roi_xywh
        box = (x, y, x + rw, y + rh)
    else:
        box = (0, 0, w, h)
    x0, y0 = int(max(0, np.floor(box[0]))), int(max(0, np.floor(box[1])))
    x1, y1 = int(min(w, np.ceil(box[2]))), int(min(h, np.ceil(box[3])))
    if x1 - x0 < 8 or y1 - y0 < 8:
        raise TrackingError(f"the region of interest {box} lies outside the {w}x{h} image")
    return x0, y0, x1, y1
