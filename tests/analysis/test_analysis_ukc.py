"""Under-keel clearance checked against hand geometry of a box barge and a rounded bilge."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vesselmotion.analysis.errors import AnalysisError
from vesselmotion.analysis.ukc import CORNER_NAMES, HullGeometry, UkcInputs, keel_sinkage_m, tide_at, ukc

L, B, T, KG = 200.0, 32.0, 12.0, 9.0


def _motions(heave=0.0, roll=0.0, pitch=0.0, yaw=0.0) -> np.ndarray:
    return np.array([[0.0, 0.0, heave, roll, pitch, yaw]])


@pytest.mark.parametrize("phi_deg", [1.0, 5.0, 15.0, -8.0])
def test_roll_of_a_box_barge(phi_deg: float) -> None:
    # The bilge corner on the low side, (y = -/+B/2, z = -KG) about the CoG, rotated by phi
    # about x: z' = y sin(phi) + z cos(phi). Positive roll lowers starboard (y < 0):
    #   sinkage = -KG - z' = (B/2) sin|phi| - KG (1 - cos phi)
    # (the half-beam lever, less the lift of a point KG below the centre it swings about).
    phi = math.radians(phi_deg)
    expected = (B / 2) * math.sin(abs(phi)) - KG * (1 - math.cos(phi))
    sinkage, corner = keel_sinkage_m(_motions(roll=phi_deg), HullGeometry(L, B, KG), KG)
    assert sinkage[0] == pytest.approx(expected, abs=1e-9)
    low_side = "starboard" if phi_deg > 0 else "port"
    assert CORNER_NAMES[corner[0]].endswith(low_side)
    # UKC = depth + tide - draft - sinkage.
    result = ukc([0.0], _motions(roll=phi_deg), UkcInputs(14.0, T, HullGeometry(L, B, KG)), 1.5)
    assert result.ukc_m[0] == pytest.approx(14.0 + 1.5 - T - expected)


def test_pitch_heave_and_yaw() -> None:
    hull = HullGeometry(L, B, KG, lcg_m=-4.0)  # CoG 4 m aft of mid-length: bow end at x = 104 m
    theta = math.radians(0.5)
    # Positive pitch lowers the bow: x' terms -x sin(theta); bow corner at x = L/2 - lcg.
    expected = (L / 2 + 4.0) * math.sin(theta) - KG * (1 - math.cos(theta))
    sinkage, corner = keel_sinkage_m(_motions(pitch=0.5), hull, KG)
    assert sinkage[0] == pytest.approx(expected, abs=1e-9)
    assert CORNER_NAMES[corner[0]].startswith("fwd")
    # Heave alone moves every point: sinkage = -heave; yaw moves nothing vertically.
    assert keel_sinkage_m(_motions(heave=-0.3, yaw=30.0), hull, KG)[0][0] == pytest.approx(0.3)


def test_rounded_bilge() -> None:
    # Bilge radius r: the low point is on the arc centred at (y = -(B/2 - r), z = -KG + r):
    #   z_low = -(B/2 - r) sin(phi) + (r - KG) cos(phi) - r
    #   sinkage = -KG - z_low = (B/2 - r) sin(phi) + r - r cos(phi) - KG (1 - cos(phi))
    r, phi = 2.0, math.radians(10.0)
    expected = (B / 2 - r) * math.sin(phi) + r * (1 - math.cos(phi)) - KG * (1 - math.cos(phi))
    sinkage, _ = keel_sinkage_m(_motions(roll=10.0), HullGeometry(L, B, KG, bilge_radius_m=r), KG)
    assert sinkage[0] == pytest.approx(expected, abs=1e-9)
    # Upright, the bilge radius changes nothing.
    assert keel_sinkage_m(_motions(), HullGeometry(L, B, KG, bilge_radius_m=r), KG)[0][0] == pytest.approx(0.0, abs=1e-12)


def test_tide_interpolation_and_kg_default() -> None:
    levels_t, levels = np.array([0.0, 600.0]), np.array([1.0, 2.2])
    assert tide_at([150.0, 600.0], levels_t, levels) == pytest.approx([1.3, 2.2])
    with pytest.raises(AnalysisError, match="levels only from"):
        tide_at([700.0], levels_t, levels)
    inputs = UkcInputs(15.0, T, HullGeometry(L, B))
    assert inputs.kg_m == T  # the CoG at the waterline when KG is not known
    motions = np.vstack([_motions(), np.full((1, 6), np.nan)])
    result = ukc([0.0, 300.0], motions, inputs, tide_at([0.0, 300.0], levels_t, levels))
    assert result.ukc_m[0] == pytest.approx(15.0 + 1.0 - T)
    assert math.isnan(result.ukc_m[1]) and result.corner[1] == -1
    assert result.minimum() == (pytest.approx(4.0), 0.0, result.minimum()[2])
    assert result.fraction_below(5.0) == 1.0


def test_bad_geometry_is_refused() -> None:
    with pytest.raises(AnalysisError, match="beam"):
        HullGeometry(L, -1.0)
    with pytest.raises(AnalysisError, match="exceeds half the beam"):
        HullGeometry(L, B, bilge_radius_m=20.0)
