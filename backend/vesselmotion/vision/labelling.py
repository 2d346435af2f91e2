"""Which model corner each image corner of a detected cube could be: the labellings.

A cube seen in an image (a :class:`CubeCandidate`: 2-3 face quadrilaterals sharing edges)
fits every rotation of the cube equally well. :func:`enumerate_labellings` lists the
rotations that are physically possible; :mod:`.identity` chooses among them (and among the
assignments of candidates to the vessel's targets) by one joint rigid fit.

The first image face is given each of the 6 model faces in each of its 4 cyclic alignments
(24 = the rotations of the cube); the labels spread to the other faces through their shared
edges. Two faces traverse their shared edge in opposite directions, in the image as on the
model, so a consistent spread is a proper rotation, never a mirror image. Kept are the
labellings in which the bottom face ``-z`` is not visible (a cuboid stands on the deck) and
the target's vertical edges point up in the image within ``max_tilt_deg`` ("+z up": the
camera is mounted upright). For the usual oblique view (top and two sides) 4 remain: the 4
yaws, which only the vessel's geometry (or the camera's viewing side) can tell apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..targets import CUBOID_FACES

__all__ = ["CubeCandidate", "Labelling", "LabellingConfig", "enumerate_labellings", "VIEWING_SIDES"]

#: Words accepted by ``LabellingConfig.viewing_side``: where the camera stands relative to
#: the vessel's centre (its origin): starboard y < 0, port y > 0, bow x > 0, stern x < 0.
VIEWING_SIDES = {"starboard": (1, -1.0), "port": (1, 1.0), "bow": (0, 1.0), "stern": (0, -1.0)}


@dataclass(frozen=True)
class CubeCandidate:
    """A cube found in an image, before its corners are named.

    Attributes
    ----------
    xy_px : ndarray (N, 2)
        Image corners, raw pixels (N = 7 for three faces, 6 for two).
    observed : ndarray (N,) of bool
        False for a corner that is hidden (occluded) and only extrapolated from its edges;
        hidden corners take part in the labelling but not in any fit or output.
    faces : tuple of (int, int, int, int)
        Each face's corners (indices into ``xy_px``) in the order of the model faces of
        ``CUBOID_FACES``: counter-clockwise seen from outside, i.e. negative signed area
        in image coordinates (y down).
    face_ids : tuple of int
        Detector-wide ids of the faces (two candidates sharing a face cannot both be used).
    """

    xy_px: np.ndarray
    observed: np.ndarray
    faces: tuple[tuple[int, int, int, int], ...]
    face_ids: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        xy = np.asarray(self.xy_px, dtype=float)
        obs = np.asarray(self.observed, dtype=bool).reshape(-1)
        if xy.ndim != 2 or xy.shape[1] != 2 or obs.shape != (xy.shape[0],):
            raise ValueError(f"xy_px must be (N, 2) with observed (N,), got {xy.shape} and {obs.shape}")
        if not 2 <= len(self.faces) <= 3 or any(len(f) != 4 for f in self.faces):
            raise ValueError(f"a cube candidate has 2 or 3 four-cornered faces, got {self.faces}")
        used = sorted({i for f in self.faces for i in f})
        if used != list(range(xy.shape[0])):
            raise ValueError("every corner of xy_px must belong to a face, and faces may name no other")
        object.__setattr__(self, "xy_px", xy)
        object.__setattr__(self, "observed", obs)

    @property
    def size_px(self) -> float:
        """Largest extent of the corners, pixels."""
        return float(np.max(np.ptp(self.xy_px, axis=0)))


@dataclass(frozen=True)
class Labelling:
    """Model corner name of every image corner and model face name of every image face."""

    corners: tuple[str, ...]
    faces: tuple[str, ...]


@dataclass(frozen=True)
class LabellingConfig:
    """How labellings are chosen.

    Attributes
    ----------
    max_tilt_deg : float
        Largest angle between a target's vertical edges and the image's vertical (the
        camera is mounted upright). The wrong "which face is the top" labellings tilt by
        60 degrees or more in an oblique view.
    max_rms_px : float
        Largest joint reprojection RMS of an accepted hypothesis, pixels.
    min_ratio : float
        The runner-up's RMS must be at least this many times the best one's.
    rms_floor_px : float
        The best RMS is taken as at least this (corner precision) in the ratio.
    match_fraction : float
        A predicted target takes a candidate only if the RMS distance between prediction
        and candidate corners is below this fraction of the candidate's size (plus 5 px).
    rival_fraction : float
        Two hypotheses are rivals (different answers) when they project some corner of a
        target more than this fraction of the smallest candidate's size (at least 3 px)
        apart; hypotheses that agree are one answer seen through different faces.
    outlier_px : float
        After a fit, corners whose residual exceeds ``max(outlier_px, 4 x median)`` are
        dropped (at most a quarter of them) and the rest solved again.
    viewing_side : tuple of str
        Optional words of ``VIEWING_SIDES`` (e.g. ``("starboard", "bow")``, or the string
        ``"starboard bow"``): which side of the vessel the camera stands on.
    """

    max_tilt_deg: float = 40.0
    max_rms_px: float = 2.0
    min_ratio: float = 3.0
    rms_floor_px: float = 0.5
    match_fraction: float = 0.5
    rival_fraction: float = 0.3
    outlier_px: float = 1.0
    viewing_side: tuple[str, ...] | str = ()

    def __post_init__(self) -> None:
        sides = self.viewing_side
        if isinstance(sides, str):
            sides = sides.replace("+", " ").replace(",", " ").split()
        words = tuple(str(w).lower() for w in sides)
        bad = [w for w in words if w not in VIEWING_SIDES]
        if bad:
            raise ValueError(f"viewing_side words must be among {sorted(VIEWING_SIDES)}, got {bad}")
        if {"port", "starboard"} <= set(words) or {"bow", "stern"} <= set(words):
            raise ValueError(f"viewing_side cannot name opposite sides, got {words}")
        object.__setattr__(self, "viewing_side", words)
        if not (self.max_rms_px > 0 and self.rms_floor_px > 0 and self.outlier_px > 0):
            raise ValueError("max_rms_px, rms_floor_px and outlier_px must be > 0")
        if not self.min_ratio >= 1:
            raise ValueError(f"min_ratio must be >= 1, got {self.min_ratio}")
        if not 0 < self.max_tilt_deg < 90:
            raise ValueError(f"max_tilt_deg must be in (0, 90), got {self.max_tilt_deg}")


def enumerate_labellings(candidate: CubeCandidate, max_tilt_deg: float = 40.0) -> tuple[Labelling, ...]:
    """The labellings of a candidate with ``-z`` hidden and the vertical edges upright."""
    out = []
    first = candidate.faces[0]
    for name, (_, cycle) in CUBOID_FACES.items():
        for k in range(4):
            start = {first[i]: cycle[(i + k) % 4] for i in range(4)}
            lab = _spread(candidate, start, name)
            if lab is not None and "-z" not in lab.faces and _upright(candidate, lab, max_tilt_deg):
                out.append(lab)
    return tuple(out)


def _spread(candidate: CubeCandidate, labels: dict[int, str], first_face: str) -> Labelling | None:
    """Spread the first face's labels over the other faces through shared edges."""
    faces = candidate.faces
    face_names: dict[int, str] = {0: first_face}
    pending = list(range(1, len(faces)))
    while pending:
        ready = [f for f in pending if sum(c in labels for c in faces[f]) >= 2]
        if not ready:
            return None
        f = ready[0]
        match = _matching_face(faces[f], labels, set(face_names.values()))
        if match is None:
            return None
        name, k = match
        cycle = CUBOID_FACES[name][1]
        for i, c in enumerate(faces[f]):
            labels[c] = cycle[(i + k) % 4]
        face_names[f] = name
        pending.remove(f)
    corners = tuple(labels[i] for i in range(len(candidate.xy_px)))
    if len(set(corners)) != len(corners):
        return None
    return Labelling(corners, tuple(face_names[i] for i in range(len(faces))))


def _matching_face(face, labels: dict[int, str], used: set[str]):
    """The (model face, alignment) agreeing with every already labelled corner of ``face``."""
    for name, (_, cycle) in CUBOID_FACES.items():
        if name in used:
            continue
        for k in range(4):
            if all(labels.get(c, cycle[(i + k) % 4]) == cycle[(i + k) % 4] for i, c in enumerate(face)):
                return name, k
    return None


def _upright(candidate: CubeCandidate, lab: Labelling, max_tilt_deg: float) -> bool:
    """True when the labelled vertical edges (from -z to +z) point up in the image."""
    dirs = []
    for face in candidate.faces:
        for i in range(4):
            a, b = face[i], face[(i + 1) % 4]
            na, nb = lab.corners[a], lab.corners[b]
            if na[:4] == nb[:4]:  # same x and y signs: a vertical (z) edge
                lo, hi = (a, b) if na[4] == "-" else (b, a)
                d = candidate.xy_px[hi] - candidate.xy_px[lo]
                dirs.append(d / max(float(np.linalg.norm(d)), 1e-9))
    if not dirs:
        return False
    mean = np.mean(dirs, axis=0)
    cos_tilt = -mean[1] / max(float(np.linalg.norm(mean)), 1e-12)  # image up is -y
    return bool(cos_tilt >= np.cos(np.radians(max_tilt_deg)))
