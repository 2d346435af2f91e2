"""Ready-made scenes: the source study's model set-up and a lone cube for static tests."""

from __future__ import annotations

import numpy as np

from ..motion.transforms import transform_from
from ..targets import Target, Vessel, cuboid_corners
from ..vision.camera import CameraModel
from .markers import marker_bodies, marker_target
from .scene import Body, Lighting, Scene, Surface, cuboid_body, prism_body

__all__ = ["study_camera", "look_at", "default_scene", "single_cube_scene", "FLOOR_TEXTURE", "marker_scene",
           "hull_edges_target"]

#: The camera of the default scenes at 1920x1080; other resolutions scale it.
REFERENCE_WH = (1920, 1080)
#: The lone cube's floor: relative brightness modulation of its texture (a matt, grainy floor).
FLOOR_TEXTURE = 0.12
_F_PX = (1752.0, 1748.5)
_PP_OFFSET_PX = (12.3, -7.9)  # principal point minus image centre, at 1920x1080
_DIST = (-0.12, 0.05, 4.0e-4, -3.0e-4, 0.0)

_WHITE_PAINT = (0.92, 0.92, 0.90)


def study_camera(resolution_wh: tuple[int, int] = REFERENCE_WH) -> CameraModel:
    """A 1920x1080 camera (fx ~ fy ~ 1750 px, off-centre principal point, barrel distortion).

    Another resolution keeps the field of view across the width: focal lengths and the
    principal point's offset scale by ``width / 1920`` (square pixels), the distortion
    coefficients (in normalised coordinates) are unchanged.
    """
    w, h = (int(v) for v in resolution_wh)
    if w < 16 or h < 16:
        raise ValueError(f"resolution must be at least 16x16, got {w}x{h}")
    s = w / REFERENCE_WH[0]
    K = np.array([
        [_F_PX[0] * s, 0.0, (w - 1) / 2 + _PP_OFFSET_PX[0] * s],
        [0.0, _F_PX[1] * s, (h - 1) / 2 + _PP_OFFSET_PX[1] * s],
        [0.0, 0.0, 1.0],
    ])
    return CameraModel(K, np.array(_DIST), (w, h))


def look_at(eye_m, target_m) -> np.ndarray:
    """T_cam_from_earth (4, 4) of a level camera (no roll) at ``eye_m`` looking at ``target_m``.

    Camera axes are OpenCV's (x right, y down, z forward); earth z is up.
    """
    eye = np.asarray(eye_m, dtype=float).reshape(3)
    z = np.asarray(target_m, dtype=float).reshape(3) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: the camera may not look straight up or down")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return transform_from(R, -R @ eye)


def _hull_profile(length_m: float, beam_m: float) -> list[tuple[float, float]]:
    """The hull's waterplane (= deck outline), (x, y) counter-clockwise from the stern's
    starboard corner: transom corner, quarter, shoulder, stem, then the port side."""
    half_l, half_b = length_m / 2, beam_m / 2
    return [
        (-half_l, -0.80 * half_b), (-half_l + 0.10, -half_b), (0.33 * half_l, -half_b),
        (half_l, -0.20 * half_b), (half_l, 0.20 * half_b), (0.33 * half_l, half_b),
        (-half_l + 0.10, half_b), (-half_l, 0.80 * half_b),
    ]


def hull_edges_target(length_m: float = 2.6, beam_m: float = 0.40, deck_z_m: float = 0.10,
                      stem_low_z_m: float = 0.04) -> Target:
    """The hull's straight edges that the default camera (on the starboard bow) sees, as a
    ``points`` target with declared edges (``Target.line_edges``): the starboard sheer line
    (deck edge) along the parallel middle body and along the bow, ~600 px each at 1080p,
    and the stem's two vertical edges from the deck down to ``stem_low_z_m`` (4 cm above
    the still water: the water may cover them lower down), the starboard one against the
    bow's side, the port one the stem's outline against the water. The stem is the part of
    the model nearest the camera and the sheer line runs the model's length, so these edges
    fix the depth along the camera's line of sight, which the targets on deck leave
    loosest. Left out: the port deck edge (behind the bridge and the cubes, faint against
    the water), the short transom corner and the stem's short top edge."""
    _, (qx, qy), (hx, hy), (bx, by), (px, py) = _hull_profile(length_m, beam_m)[:5]
    points = {"quarter_stbd": [qx, qy, deck_z_m], "shoulder_stbd": [hx, hy, deck_z_m],
              "stem_stbd": [bx, by, deck_z_m], "stem_stbd_low": [bx, by, stem_low_z_m],
              "stem_port": [px, py, deck_z_m], "stem_port_low": [px, py, stem_low_z_m]}
    return Target("hull", "points", points, line_edges=(
        ("quarter_stbd", "shoulder_stbd"), ("shoulder_stbd", "stem_stbd"), ("stem_stbd", "stem_stbd_low"),
        ("stem_port", "stem_port_low")))


def _hull(length_m: float, beam_m: float, deck_z_m: float, keel_z_m: float) -> Body:
    """A box-ish hull: parallel middle body, a bow tapering to a narrow stem, a squared stern."""
    profile = _hull_profile(length_m, beam_m)
    topsides, bottom, deck = (0.52, 0.53, 0.56), (0.45, 0.12, 0.10), (0.20, 0.25, 0.21)
    return prism_body("hull", profile, 2, (keel_z_m, deck_z_m), (topsides, bottom, deck),
                      layer=0, clip_at_water=True)


def _bridge(deck_z_m: float) -> tuple[Target, Body]:
    """The superstructure: a block with a raked front, 10 corners (a ``points`` target)."""
    z0 = deck_z_m
    profile = [(-1.05, z0), (-0.80, z0), (-0.80, z0 + 0.09), (-0.84, z0 + 0.14), (-1.05, z0 + 0.14)]
    where = ("aft_bottom", "fwd_bottom", "fwd_mid", "fwd_top", "aft_top")
    names = tuple(f"stbd_{w}" for w in where) + tuple(f"port_{w}" for w in where)
    body = prism_body("bridge", profile, 1, (-0.15, 0.15), ((0.86, 0.86, 0.83),) * 3,
                      layer=1, target="bridge", point_names=names)
    # The block's mesh goes with vessel.json (bridge.obj), as a ship's superstructure mesh
    # would: with its faces the tracker measures the bridge's edges, not just its corners.
    faces = tuple(tuple(names[i] for i in f) for f in body.faces)
    target = Target("bridge", "points", dict(zip(names, body.vertices_m)), mesh="bridge.obj", faces=faces)
    return target, body


def _cube(name: str, x_m: float, deck_z_m: float, size_m: float) -> tuple[Target, Body]:
    size = np.full(3, size_m)
    pos = np.array([x_m, 0.0, deck_z_m])
    target = Target(name, "cuboid", cuboid_corners(size, pos, np.zeros(3)), size_m=size,
                    position_m=pos, rpy_deg=np.zeros(3))
    return target, cuboid_body(target, _WHITE_PAINT)


def default_scene(resolution_wh: tuple[int, int] = REFERENCE_WH) -> Scene:
    """The source study's set-up: a 1:100 model (2.6 m x 0.4 m) with two 80 mm cubes and a bridge.

    Vessel axes: CoG on the waterline amidships; deck at z = +0.10 m, keel at -0.13 m.
    Cubes on the centreline at x = +0.70 m (``cube_fwd``) and -0.60 m (``cube_aft``);
    the bridge block spans x = -1.05 .. -0.80 m, 0.30 m wide, 0.14 m tall. The vessel
    also declares the hull's own straight edges on the camera's side as a target
    (:func:`hull_edges_target`, named ``hull``). The camera
    stands on the starboard-forward quarter, ~3.1 m from the model, 1.35 m above the
    water, looking down ~24 deg, so each cube shows its top, forward and starboard faces.
    """
    deck_z = 0.10
    fwd, fwd_body = _cube("cube_fwd", 0.70, deck_z, 0.08)
    aft, aft_body = _cube("cube_aft", -0.60, deck_z, 0.08)
    bridge, bridge_body = _bridge(deck_z)
    vessel = Vessel("synthetic 1:100 model", (fwd, aft, bridge, hull_edges_target(2.6, 0.40, deck_z)), scale=100.0)
    bodies = (_hull(2.6, 0.40, deck_z, -0.13), bridge_body, fwd_body, aft_body)
    T = look_at((2.0, -2.1, 1.35), (0.05, 0.0, 0.10))
    return Scene(vessel, bodies, study_camera(resolution_wh), T, Surface(level_m=0.0), Lighting())


def marker_scene(resolution_wh: tuple[int, int] = REFERENCE_WH, size_m: float = 0.08) -> Scene:
    """The default scene's model and camera with three ArUco markers instead of cubes and bridge.

    DICT_4X4_50 ids 1, 2, 3, each ``size_m`` (the black square) on an upright white plate
    standing on the deck: at x = +0.70 m and -0.60 m facing starboard-forward (yaw 30 deg)
    and at x = +0.05 m facing more forward (yaw 60 deg), so no two markers are coplanar.
    Marker axes: x along the plate, y up, z out of the marker (roll 90 deg turns +z to -y).
    """
    deck_z = 0.10
    centre_z = deck_z + 0.01 + 0.75 * size_m
    placements = (("marker_fwd", 1, 0.70, 30.0), ("marker_mid", 2, 0.05, 60.0), ("marker_aft", 3, -0.60, 30.0))
    targets = tuple(marker_target(name, "DICT_4X4_50", mid, size_m, (x, 0.0, centre_z), (90.0, 0.0, yaw))
                    for name, mid, x, yaw in placements)
    bodies = (_hull(2.6, 0.40, deck_z, -0.13),) + tuple(b for t in targets for b in marker_bodies(t))
    vessel = Vessel("synthetic 1:100 model with ArUco markers", targets, scale=100.0)
    T = look_at((2.0, -2.1, 1.35), (0.05, 0.0, 0.10))
    return Scene(vessel, bodies, study_camera(resolution_wh), T, Surface(level_m=0.0), Lighting())


def single_cube_scene(resolution_wh: tuple[int, int] = REFERENCE_WH, size_m: float = 0.08,
                      distance_m: float = 3.0, elevation_deg: float = 30.0,
                      azimuth_deg: float = 45.0) -> Scene:
    """One cube alone on a matt floor, seen obliquely (the study's static tests).

    The "vessel" is the cube itself: its origin is the cube's centre, so poses rotate the
    cube about its centre. The floor lies under the cube's reference position. The camera
    looks at the centre from ``distance_m`` away, ``elevation_deg`` above the horizontal,
    ``azimuth_deg`` from the cube's +x axis towards its -y side (so +x, -y and +z faces show).
    """
    if not (0 < elevation_deg < 90) or not (distance_m > 0) or not (size_m > 0):
        raise ValueError("need 0 < elevation_deg < 90, distance_m > 0 and size_m > 0")
    cube, body = _cube("cube", 0.0, -size_m / 2, size_m)
    vessel = Vessel(f"single {size_m * 1000:.0f} mm cube", (cube,))
    el, az = np.radians(elevation_deg), np.radians(azimuth_deg)
    eye = distance_m * np.array([np.cos(el) * np.cos(az), -np.cos(el) * np.sin(az), np.sin(el)])
    floor = Surface(level_m=-size_m / 2, base_rgb=(92.0, 90.0, 86.0), texture_amplitude=FLOOR_TEXTURE,
                    texture_scale_m=0.01, sky_rgb=None, glint_count=0)
    return Scene(vessel, (body,), study_camera(resolution_wh), look_at(eye, np.zeros(3)), floor, Lighting())
