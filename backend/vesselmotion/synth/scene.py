"""What a synthetic scene is made of: convex bodies on a vessel, a surface, light, a camera.

Geometry is in **vessel axes** (x forward, y to port, z up; metres, origin at the CoG) for
everything that moves with the vessel, and in **earth axes** (= vessel axes at t = 0) for
the water surface, the light and the camera (../shared/formats.md).

Every visible solid is a convex polyhedron (:class:`Body`). Convexity is what makes the
renderer exact and simple: the front faces of a convex body tile its silhouette without
overlapping, so they can be painted together with exact area coverage, and a line of sight
meets a convex body in one interval, which decides occlusion of the truth points.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..targets import CUBOID_CORNER_NAMES, CUBOID_FACES, Target, Vessel
from ..vision.camera import CameraModel

__all__ = ["Body", "Surface", "Lighting", "Scene", "TargetShift", "cuboid_body", "prism_body", "shifted_scene"]

_PLANAR_TOL_M = 1e-6


def _newell_normal(p: np.ndarray) -> np.ndarray:
    """Unit normal (3,) of a planar polygon (M, 3), right-handed with its vertex order."""
    q = np.roll(p, -1, axis=0)
    n = np.array([
        np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
        np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
        np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])),
    ])
    norm = float(np.linalg.norm(n))
    if norm < 1e-15:
        raise ValueError("a face has zero area")
    return n / norm


@dataclass(frozen=True)
class Body:
    """A convex polyhedron fixed to the vessel.

    Attributes
    ----------
    name : str
    vertices_m : ndarray (V, 3)
        Vertices in vessel axes, metres.
    faces : tuple of tuple of int
        Vertex indices of each face, counter-clockwise seen from outside.
    albedo_rgb : ndarray (F, 3)
        Diffuse reflectance of each face per colour channel, 0..1.
    layer : int
        Painter's layer: lower layers are drawn first (the hull 0, things on deck 1);
        within a layer the farther body is drawn first.
    clip_at_water : bool
        Cut away the part below the water surface (a hull).
    target : str or None
        Name of the vessel target whose points are vertices of this body.
    point_names : tuple of str or None
        Target point name of each vertex (same order as ``vertices_m``), when ``target``.
    normals : ndarray (F, 3)
        Outward unit normals (derived).
    offsets_m : ndarray (F,)
        Plane offsets: the body is ``{x : normals @ x <= offsets_m}`` (derived).
    """

    name: str
    vertices_m: np.ndarray
    faces: tuple[tuple[int, ...], ...]
    albedo_rgb: np.ndarray
    layer: int = 1
    clip_at_water: bool = False
    target: str | None = None
    point_names: tuple[str, ...] | None = None
    normals: np.ndarray = field(init=False, repr=False, compare=False)
    offsets_m: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        V = np.asarray(self.vertices_m, dtype=float)
        if V.ndim != 2 or V.shape[1] != 3 or V.shape[0] < 4:
            raise ValueError(f"body {self.name!r}: vertices_m must have shape (V>=4, 3), got {V.shape}")
        faces = tuple(tuple(int(i) for i in f) for f in self.faces)
        if any(len(f) < 3 or min(f) < 0 or max(f) >= V.shape[0] for f in faces):
            raise ValueError(f"body {self.name!r}: each face needs >= 3 vertex indices in 0..{V.shape[0] - 1}")
        alb = np.broadcast_to(np.asarray(self.albedo_rgb, dtype=float), (len(faces), 3)).copy()
        if np.any(alb < 0) or np.any(alb > 1):
            raise ValueError(f"body {self.name!r}: albedo_rgb must be within 0..1")
        normals = np.array([_newell_normal(V[list(f)]) for f in faces])
        offsets = np.array([float(n @ V[f[0]]) for n, f in zip(normals, faces)])
        scale = max(1.0, float(np.abs(V).max()))
        for k, f in enumerate(faces):
            if np.max(np.abs(V[list(f)] @ normals[k] - offsets[k])) > _PLANAR_TOL_M * scale:
                raise ValueError(f"body {self.name!r}: face {k} is not planar")
        if np.max(V @ normals.T - offsets) > 1e-9 * scale:
            raise ValueError(f"body {self.name!r} is not convex or a face is oriented inwards; "
                             "give faces counter-clockwise seen from outside")
        if self.point_names is not None and len(self.point_names) != V.shape[0]:
            raise ValueError(f"body {self.name!r}: point_names must name all {V.shape[0]} vertices")
        for name, arr in (("vertices_m", V), ("albedo_rgb", alb), ("normals", normals), ("offsets_m", offsets)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "faces", faces)
        if self.point_names is not None:
            object.__setattr__(self, "point_names", tuple(self.point_names))


def _oriented_outwards(vertices: np.ndarray, faces) -> tuple[tuple[int, ...], ...]:
    """Faces reordered where needed so that each is counter-clockwise seen from outside."""
    centre = vertices.mean(axis=0)
    out = []
    for f in faces:
        p = vertices[list(f)]
        out.append(tuple(f) if _newell_normal(p) @ (p.mean(axis=0) - centre) > 0 else tuple(reversed(f)))
    return tuple(out)


def prism_body(name: str, profile_m, axis: int, span_m: tuple[float, float],
               albedo: tuple, **kwargs) -> Body:
    """A right prism: a convex profile extruded along one vessel axis.

    Parameters
    ----------
    name : str
    profile_m : array-like (P, 2)
        Convex profile in the two other axes in increasing order (axis 2: (x, y); axis 1:
        (x, z); axis 0: (y, z)), metres, in order around the outline.
    axis : int
        0, 1 or 2: the vessel axis of extrusion.
    span_m : (float, float)
        (low, high) coordinate along ``axis``.
    albedo : (side_rgb, low_cap_rgb, high_cap_rgb)
        Reflectances 0..1 of the side faces, the low cap and the high cap.
    **kwargs
        Passed to :class:`Body` (layer, clip_at_water, target, point_names).
        Vertex order: the profile at ``low`` then at ``high``.
    """
    prof = np.asarray(profile_m, dtype=float).reshape(-1, 2)
    n = prof.shape[0]
    others = [a for a in range(3) if a != axis]
    V = np.zeros((2 * n, 3))
    V[:, others[0]] = np.tile(prof[:, 0], 2)
    V[:, others[1]] = np.tile(prof[:, 1], 2)
    V[:n, axis], V[n:, axis] = span_m
    sides = [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    faces = _oriented_outwards(V, sides + [tuple(range(n)), tuple(range(n, 2 * n))])
    side_rgb, low_rgb, high_rgb = (np.asarray(a, dtype=float).reshape(3) for a in albedo)
    alb = np.array([side_rgb] * n + [low_rgb, high_rgb])
    return Body(name, V, faces, alb, **kwargs)


def cuboid_body(target: Target, albedo_rgb, layer: int = 1) -> Body:
    """The body of a ``cuboid`` target: its 8 corners (named as the target's) and 6 faces."""
    if target.kind != "cuboid":
        raise ValueError(f"target {target.name!r} is a {target.kind!r}, not a cuboid")
    names = CUBOID_CORNER_NAMES
    V = np.array([target.points_m[n] for n in names])
    faces = tuple(tuple(names.index(c) for c in corners) for _, corners in CUBOID_FACES.values())
    return Body(target.name, V, faces, albedo_rgb, layer=layer, target=target.name, point_names=names)


@dataclass(frozen=True)
class Surface:
    """The earth-fixed plane under everything: water (or a floor).

    Attributes
    ----------
    level_m : float
        Height of the plane, earth z, metres.
    base_rgb : (3,) float
        Body colour of the water / floor, DN (0..255, linear).
    texture_amplitude : float
        Relative brightness modulation of the ripple/grain texture (0 = uniform).
    texture_scale_m : float
        Size of the finest texture detail, metres.
    sky_rgb : (3,) float or None
        Brightness of the sky reflected by the water (Fresnel: strong at grazing angles,
        so distant water is brighter); None for a matt floor.
    glint_count : int
        Moving specular glints around the hull (0 = none).
    glint_band_m : (float, float)
        Glints lie this far outside the vessel's outline, metres.
    """

    level_m: float = 0.0
    base_rgb: tuple[float, float, float] = (22.0, 36.0, 40.0)
    texture_amplitude: float = 0.3
    texture_scale_m: float = 0.02
    sky_rgb: tuple[float, float, float] | None = (150.0, 160.0, 170.0)
    glint_count: int = 160
    glint_band_m: tuple[float, float] = (0.01, 0.35)

    def __post_init__(self) -> None:
        if not (0 <= self.texture_amplitude < 1):
            raise ValueError(f"texture_amplitude must be in [0, 1), got {self.texture_amplitude}")
        if not (self.texture_scale_m > 0) or self.glint_count < 0:
            raise ValueError("texture_scale_m must be > 0 and glint_count >= 0")
        if not (0 <= self.glint_band_m[0] < self.glint_band_m[1]):
            raise ValueError(f"glint_band_m must be (near, far) with 0 <= near < far, got {self.glint_band_m}")


@dataclass(frozen=True)
class Lighting:
    """Sun-and-sky lighting of Lambertian faces: ``DN = 255 albedo (ambient + diffuse max(0, n.l))``.

    ``direction_earth`` points towards the light (earth axes), normalised on use.
    """

    direction_earth: tuple[float, float, float] = (-0.25, -0.35, 1.0)
    ambient: float = 0.45
    diffuse: float = 0.55
    full_scale_dn: float = 255.0

    def shade(self, albedo_rgb: np.ndarray, normals_earth: np.ndarray) -> np.ndarray:
        """Face colours (F, 3) in DN from albedos (F, 3) and outward normals (F, 3) in earth axes."""
        light = np.asarray(self.direction_earth, dtype=float)
        cos_in = np.clip(normals_earth @ (light / np.linalg.norm(light)), 0.0, None)
        return self.full_scale_dn * albedo_rgb * (self.ambient + self.diffuse * cos_in)[:, None]


@dataclass(frozen=True)
class Scene:
    """A vessel with its targets and bodies, the water, the light and one camera.

    Attributes
    ----------
    vessel : Vessel
        Targets (what vessel.json says); their points are vertices of ``bodies``.
    bodies : tuple of Body
    camera : CameraModel
        The true camera, lens distortion included.
    T_cam_from_earth : ndarray (4, 4)
        The camera's pose: maps earth-axis points into camera axes (metres).
    surface : Surface
    lighting : Lighting
    """

    vessel: Vessel
    bodies: tuple[Body, ...]
    camera: CameraModel
    T_cam_from_earth: np.ndarray
    surface: Surface = Surface()
    lighting: Lighting = Lighting()

    def __post_init__(self) -> None:
        T = np.asarray(self.T_cam_from_earth, dtype=float)
        if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
            raise ValueError(f"T_cam_from_earth must be a 4x4 rigid transform, got shape {T.shape}")
        R = T[:3, :3]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ValueError("T_cam_from_earth's rotation is not a proper rotation")
        T.setflags(write=False)
        object.__setattr__(self, "T_cam_from_earth", T)
        object.__setattr__(self, "bodies", tuple(self.bodies))
        for b in self.bodies:
            if b.target is None:
                continue
            pts = self.vessel.target(b.target).points_m
            for k, pname in enumerate(b.point_names or ()):
                if pname not in pts or not np.allclose(pts[pname], b.vertices_m[k], atol=1e-12):
                    raise ValueError(f"body {b.name!r}: vertex {k} ({pname!r}) is not the point of "
                                     f"target {b.target!r}")


@dataclass(frozen=True)
class TargetShift:
    """A target knocked out of place on deck during a clip (for target-health tests).

    From ``at_s`` on, the body of target ``target`` (and its points) sits ``offset_m``
    (vessel axes, metres) from where the vessel file declares it; the vessel file written
    with the clip keeps the declared position.
    """

    target: str
    at_s: float
    offset_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        off = np.asarray(self.offset_m, dtype=float).reshape(-1)
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise ValueError(f"a target shift's offset must be 3 finite numbers (m), got {self.offset_m!r}")
        if not np.isfinite(self.at_s):
            raise ValueError(f"a target shift's time must be finite, got {self.at_s!r}")


def shifted_scene(scene: Scene, shift: TargetShift) -> Scene:
    """The scene with ``shift.target``'s body and points moved by ``shift.offset_m``."""
    off = np.asarray(shift.offset_m, dtype=float)
    names = [t.name for t in scene.vessel.targets]
    if shift.target not in names:
        raise ValueError(f"cannot shift target {shift.target!r}: the scene's targets are {', '.join(names)}")
    targets = tuple(
        replace(t, points_m={k: p + off for k, p in t.points_m.items()},
                position_m=None if t.position_m is None else t.position_m + off)
        if t.name == shift.target else t for t in scene.vessel.targets)
    bodies = tuple(
        Body(b.name, b.vertices_m + off, b.faces, b.albedo_rgb, b.layer, b.clip_at_water, b.target, b.point_names)
        if b.target == shift.target else b for b in scene.bodies)
    return replace(scene, vessel=replace(scene.vessel, targets=targets), bodies=bodies)
