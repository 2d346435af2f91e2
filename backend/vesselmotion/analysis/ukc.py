"""Under-keel clearance (UKC) of a moored vessel from its motions, the tide and the berth's depth.

Formula, all lengths in m at the motions' scale, positive up unless said::

    UKC(t) = depth_to_chart_datum + tide(t) - static_draft - sinkage(t)

- ``depth_to_chart_datum``: depth of the bed at the berth below chart datum (positive);
  ``tide(t)``: water level above chart datum, interpolated linearly in time from a levels
  series (or constant); ``static_draft``: depth of the keel below the water surface with
  the vessel at rest in its reference pose (when the motions are zero).
- ``sinkage(t)``: how far the **lowest point of the keel** is below its position at rest,
  from heave, roll and pitch (yaw does not move anything vertically).

Hull geometry (:class:`HullGeometry`), vessel axes of ../shared/formats.md (x forward,
y to port, z up, origin at the centre of gravity, CoG): the bottom is a flat keel of
length ``length_m`` and width ``beam_m`` at ``kg_m`` below the CoG, its ends at
``x = -lcg_m ± length_m / 2``; the bilges may be rounded with radius ``bilge_radius_m``
(a box barge has 0). A point ``p`` of the hull is at earth height
``heave + R[2, :] @ p`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)``, so positive roll lowers the
starboard side and positive pitch the bow. The bottom is the set of points
``c + q`` with ``c`` on the flat keel shrunk by the bilge radius, lifted by it, and ``q`` on
a disc of radius r across the ship; its lowest point is therefore::

    z_low = min over the 4 corners c of (heave + R[2, :] @ c) - r * hypot(R[2, 1], R[2, 2])

with ``c = (-lcg ± L/2, ±(B/2 - r), -KG + r)``, and ``sinkage = -KG - z_low``. For a box
barge (r = 0) rolled by phi with no heave, the starboard bilge corner gives
``sinkage = (B/2) sin(phi) - KG (1 - cos(phi))``: it goes down by the half-beam's lever and
up a little because it swings about the CoG, KG above the keel.

``kg_m`` defaults to the draft (the CoG at the waterline), a usual estimate when the
loading condition is unknown; the smaller KG, the larger the sinkage in roll.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..motion.rotations import matrix_from_rpy
from .errors import AnalysisError

__all__ = ["HullGeometry", "UkcInputs", "UkcResult", "CORNER_NAMES", "keel_sinkage_m", "tide_at", "ukc"]

#: The corners, in the order :func:`keel_sinkage_m` numbers them.
CORNER_NAMES = ("aft starboard", "aft port", "fwd starboard", "fwd port")


def _positive(name: str, value: float, zero_ok: bool = False) -> float:
    v = float(value)
    if not (math.isfinite(v) and (v >= 0 if zero_ok else v > 0)):
        raise AnalysisError(f"{name} must be a finite number {'>= 0' if zero_ok else '> 0'} (m), got {value!r}")
    return v


@dataclass(frozen=True)
class HullGeometry:
    """The vessel's bottom (module docstring); metres."""

    length_m: float
    beam_m: float
    kg_m: float | None = None
    lcg_m: float = 0.0
    bilge_radius_m: float = 0.0

    def __post_init__(self) -> None:
        _positive("length", self.length_m)
        _positive("beam", self.beam_m)
        if self.kg_m is not None:
            _positive("KG (height of the CoG above the keel)", self.kg_m, zero_ok=True)
        if not math.isfinite(self.lcg_m):
            raise AnalysisError(f"LCG must be a finite number (m), got {self.lcg_m!r}")
        r = _positive("bilge radius", self.bilge_radius_m, zero_ok=True)
        if r > self.beam_m / 2:
            raise AnalysisError(f"bilge radius {r} m exceeds half the beam ({self.beam_m / 2} m)")


@dataclass(frozen=True)
class UkcInputs:
    """The berth's depth below chart datum, the static draft and the hull; metres."""

    depth_m: float
    draft_m: float
    hull: HullGeometry

    def __post_init__(self) -> None:
        _positive("depth to chart datum", self.depth_m)
        _positive("static draft", self.draft_m)

    @property
    def kg_m(self) -> float:
        return self.draft_m if self.hull.kg_m is None else float(self.hull.kg_m)


@dataclass(frozen=True)
class UkcResult:
    """UKC per sample (NaN where the motions were not measured); metres.

    ``corner`` is the index into :data:`CORNER_NAMES` of the lowest point (-1 when NaN).
    """

    t_s: np.ndarray
    ukc_m: np.ndarray
    sinkage_m: np.ndarray
    tide_m: np.ndarray
    corner: np.ndarray

    def minimum(self) -> tuple[float, float, str] | None:
        """(least UKC, its time, its corner) or None when nothing was measured."""
        ok = np.isfinite(self.ukc_m)
        if not np.any(ok):
            return None
        i = int(np.flatnonzero(ok)[np.argmin(self.ukc_m[ok])])
        return float(self.ukc_m[i]), float(self.t_s[i]), CORNER_NAMES[int(self.corner[i])]

    def fraction_below(self, threshold_m: float) -> float:
        """Share of the measured samples with UKC below ``threshold_m``."""
        ok = np.isfinite(self.ukc_m)
        return float(np.mean(self.ukc_m[ok] < threshold_m)) if np.any(ok) else math.nan


def keel_sinkage_m(motions, hull: HullGeometry, kg_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``(sinkage (N,), lowest corner (N,))`` of the keel's lowest point (module docstring).

    Parameters
    ----------
    motions : array_like (N, 6)
        surge, sway, heave [m], roll, pitch, yaw [deg] of the CoG.
    hull : HullGeometry
    kg_m : float
        Height of the CoG above the keel, m.
    """
    m = np.asarray(motions, dtype=float).reshape(-1, 6)
    r = float(hull.bilge_radius_m)
    half_l, half_b = hull.length_m / 2.0, hull.beam_m / 2.0 - r
    corners = np.array([[x - hull.lcg_m, y, -kg_m + r] for x in (-half_l, half_l) for y in (-half_b, half_b)])
    row = matrix_from_rpy(np.radians(np.nan_to_num(m[:, 3:6])))[:, 2, :]  # earth z of vessel axes (N, 3)
    z = m[:, 2:3] + row @ corners.T - r * np.hypot(row[:, 1], row[:, 2])[:, None]  # (N, 4)
    bad = ~np.all(np.isfinite(m[:, 2:5]), axis=1)
    lowest = np.argmin(z, axis=1)
    sinkage = -kg_m - z[np.arange(z.shape[0]), lowest]
    sinkage[bad] = np.nan
    lowest[bad] = -1
    return sinkage, lowest


def tide_at(t_s, tide_t_s, level_m) -> np.ndarray:
    """Water level above chart datum at ``t_s``, linear between the levels series' samples.

    Raises
    ------
    AnalysisError
        When a time falls outside the levels series (no extrapolation: give levels that
        cover the record, or a constant tide).
    """
    t = np.asarray(t_s, dtype=float)
    tt, lv = np.asarray(tide_t_s, dtype=float).reshape(-1), np.asarray(level_m, dtype=float).reshape(-1)
    if tt.size == 0 or tt.size != lv.size:
        raise AnalysisError(f"a levels series needs times and levels of equal length, got {tt.size} and {lv.size}")
    if tt.size > 1 and np.any(np.diff(tt) <= 0):
        raise AnalysisError("the levels' times must increase")
    if t.size and (t.min() < tt[0] - 1e-9 or t.max() > tt[-1] + 1e-9):
        raise AnalysisError(f"the motions run from t = {t.min():g} to {t.max():g} s but the tide levels only from "
                            f"{tt[0]:g} to {tt[-1]:g} s: give levels covering the record (same clock), or a constant tide")
    return np.interp(t, tt, lv) if tt.size > 1 else np.full(t.shape, lv[0])


def ukc(t_s, motions, inputs: UkcInputs, tide_m) -> UkcResult:
    """UKC per sample (module docstring).

    Parameters
    ----------
    t_s : array_like (N,)
    motions : array_like (N, 6)
        Motions of the CoG (m, deg), NaN where not measured.
    inputs : UkcInputs
    tide_m : float or array_like (N,)
        Water level above chart datum at each sample (see :func:`tide_at`).
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    tide = np.broadcast_to(np.asarray(tide_m, dtype=float), t.shape).copy()
    sinkage, corner = keel_sinkage_m(motions, inputs.hull, inputs.kg_m)
    clearance = inputs.depth_m + tide - inputs.draft_m - sinkage
    return UkcResult(t, clearance, sinkage, tide, corner)
