"""The UKC alarm tests' series: a box barge heeling in stages, its transitions worked out by
hand, and a site streaming it as a **1:100 model** at 10 frames/s.

The barge (prototype): beam B = 20 m, KG = 5 m, static draft 5 m at a berth 7 m below chart
datum, tide 0: UKC at rest 2.0 m. Rolled by phi (no heave, no pitch) its lowest bilge
corner goes down by ``s = (B/2) sin|phi| - KG (1 - cos phi)`` (the corner swings about the
CoG, KG above the keel), so UKC = 2 - s:

=======  ======================================  ========
phi      s = 10 sin phi - 5 (1 - cos phi)        UKC (m)
=======  ======================================  ========
0        0                                       2.0
1 deg    0.174524 - 0.000762 = 0.173763          1.8262
3 deg    0.523360 - 0.006852 = 0.516508          1.4835
-6 deg   1.045285 - 0.027391 = 1.017894          0.9821
5 deg    0.871557 - 0.019027 = 0.852530          1.1475
=======  ======================================  ========

Alarm settings: threshold T = 1.0 m, margin 0.5 m (warning below 1.5 m), hysteresis 0.1
(alarm clears at >= 1.1 m, warning at >= 1.65 m), holds 30 s up and 60 s down, no_data
after 60 s, window 60 s with 80 % coverage. One sample a second, t = i:

=========  =======  ===================================================================
i          phi      what the machine sees (least UKC of samples i-59 .. i)
=========  =======  ===================================================================
0-99       0        first value at i = 47 (48 samples = 80 %): no_data -> normal (2.0)
100-199    3 deg    1.4835 < 1.5 from 100; held 30 s -> warning at 130
200-299    -6 deg   0.9821 < 1.0 from 200 (port bilge); held 30 s -> alarm at 230
300-399    5 deg    sample 299 leaves at 359: 1.1475 >= 1.1; 60 s -> warning at 419
400-599    1 deg    sample 399 leaves at 459: 1.8262 >= 1.65; 60 s -> normal at 519
600-669    lost     last measured 599; 659 - 599 = 60 s -> no_data at 659
670-       0        48 measured samples at 717 -> normal (2.0)
=========  =======  ===================================================================

Live (tests/workers/test_ukc_alarm_wiring.py, tests/api/test_api_ukc_alarm.py): the same
barge as a 1:100 model: beam 0.2 m, KG 0.05 m, draft 0.05 m, depth 0.06 m below chart
datum with the tide at 0.01 m (a levels series, flat, in POSIX seconds: the interpolation
path), threshold 0.01 m (1.0 m prototype). Sample i is at t = T0 + i / 10 (1 prototype
second apart), so the transition at prototype second i comes at T0 + i / 10.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vesselmotion.criteria import AlarmSettings
from vesselmotion.db.repositories import berths, cameras, sources, ukc, vessels
from vesselmotion.db.session import session_scope

#: The alarm settings of the table (prototype).
SETTINGS = AlarmSettings(hold_s=30.0, clear_hold_s=60.0, hysteresis=0.1, no_data_timeout_s=60.0,
                         ukc_window_s=60.0, min_coverage=0.8, ukc_warning_margin_m=0.5)
N = 720


def sinkage(phi_deg: float, half_beam: float = 10.0, kg: float = 5.0) -> float:
    """How far the lowest bilge corner of the heeled barge goes down (m)."""
    phi = math.radians(phi_deg)
    return half_beam * math.sin(abs(phi)) - kg * (1 - math.cos(phi))


#: UKC (prototype m) of the barge heeled by phi (deg), from the box barge formula.
UKC = {phi: 2.0 - sinkage(phi) for phi in (0.0, 1.0, 3.0, -6.0, 5.0)}
# (i, from, to, value, threshold) from the table above
EXPECTED = [(47, "no_data", "normal", UKC[0.0], 1.5),
            (130, "normal", "warning", UKC[3.0], 1.5),
            (230, "warning", "alarm", UKC[-6.0], 1.0),
            (419, "alarm", "warning", UKC[5.0], 1.1),
            (519, "warning", "normal", UKC[1.0], 1.65),
            (659, "normal", "no_data", None, None),
            (717, "no_data", "normal", UKC[0.0], 1.5)]


def roll_deg(i: int) -> float:
    """The heel of sample i (deg; NaN: not measured)."""
    for end, phi in ((100, 0.0), (200, 3.0), (300, -6.0), (400, 5.0), (600, 1.0), (670, math.nan)):
        if i < end:
            return phi
    return 0.0


T0 = 1_700_000_000.0
SCALE = 100.0
FPS = 10.0
ALARM_SETTINGS = {"hold_s": 30.0, "clear_hold_s": 60.0, "hysteresis": 0.1,
                  "no_data_timeout_s": 60.0, "ukc_window_s": 60.0, "ukc_warning_margin_m": 0.5,
                  "min_coverage": 0.8}
UKC_SETTINGS = {"depth_to_chart_datum_m": 0.06, "static_draft_m": 0.05, "length_m": 0.6,
                "beam_m": 0.2, "kg_m": 0.05, "lcg_m": 0.0, "bilge_radius_m": 0.0, "tide_m": None,
                "tide_levels": {"t": [T0 - 10.0, T0 + 200.0], "level": [0.01, 0.01]},
                "threshold_m": 0.01}
#: The last sample is N - 1; a tick 6 model seconds (60 prototype) later -> no_data.
TICK_T = T0 + (N - 1) / FPS + 6.0
EXPECTED_TICK = (TICK_T, "normal", "no_data", None, None)
__all__ = ["SETTINGS", "UKC", "sinkage", "roll_deg", "T0", "SCALE", "FPS", "N", "EXPECTED",
           "EXPECTED_TICK", "TICK_T", "ALARM_SETTINGS", "UKC_SETTINGS", "UkcSite", "add_ukc_site",
           "rows", "t_of"]


def t_of(i: int) -> float:
    return T0 + i / FPS


def rows(first: int = 0, end: int = N) -> list[tuple]:
    """Sample rows (frame, t_s, surge..yaw, rms_px, n_points, status), model scale."""
    out = []
    for i in range(first, end):
        phi = roll_deg(i)
        if math.isnan(phi):
            out.append((i, t_of(i), None, None, None, None, None, None, None, 0, "lost"))
        else:
            out.append((i, t_of(i), 0.0, 0.0, 0.0, phi, 0.0, 0.0, 0.3, 16, "ok"))
    return out


@dataclass(frozen=True)
class UkcSite:
    berth: int
    plain_berth: int
    stream: int
    plain_stream: int


def add_ukc_site(sessions, with_ukc: bool = True) -> UkcSite:  # noqa: ANN001
    """Berth "Quay U" (UKC settings, no motion criteria) and berth "Quay P" (neither), each
    with a camera and a 10 frame/s stream of the 1:100 model "MV Barge"."""
    from vesselmotion.workers import alarm_store

    with session_scope(sessions) as s:
        vessel = vessels.create_vessel(s, "MV Barge", {"name": "MV Barge"}, scale=SCALE)
        made = []
        for name in ("Quay U", "Quay P"):
            berth = berths.create_berth(s, name)
            camera = cameras.create_camera(s, berth.id, f"cam {name}")
            stream = sources.create_source(s, sources.SourceSpec(
                kind="stream", berth_id=berth.id, camera_id=camera.id, vessel_id=vessel.id,
                uri="rtsp://127.0.0.1:1/cam", fps=FPS))
            alarm_store.save_criteria(s, berth.id, None, {}, ALARM_SETTINGS)
            made.append((berth.id, stream.id))
        if with_ukc:
            ukc.put_ukc_settings(s, made[0][0], UKC_SETTINGS)
        return UkcSite(made[0][0], made[1][0], made[0][1], made[1][1])
