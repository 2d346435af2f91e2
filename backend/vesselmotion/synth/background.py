"""The earth-fixed background: a textured water (or floor) plane and moving glints.

The plane is static in earth axes and the camera does not move, so its image is computed
once per clip (ray-plane intersection through the true, distorted camera) and copied into
every frame; only the glints change from frame to frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import ConvexHull

from .scene import Scene

__all__ = ["surface_image", "GlintField"]

_TEXTURE_TEXELS = 512
_OCTAVES = ((1.0, 0.5), (3.0, 0.3), (9.0, 0.2))  # (scale factor, weight) of each texture octave
_GRID_STEP_PX = 8
_R0_WATER = 0.02  # Fresnel reflectance of water at normal incidence (n = 1.33)
_FAR_M = 60.0


def _periodic_noise(rng: np.random.Generator, corr_texels: float = 2.0) -> np.ndarray:
    """A tileable, smooth random field (N, N), zero mean, unit standard deviation."""
    n = _TEXTURE_TEXELS
    white = rng.standard_normal((n, n))
    f = np.fft.fftfreq(n)
    gain = np.exp(-0.5 * (2 * np.pi * corr_texels) ** 2 * (f[:, None] ** 2 + f[None, :] ** 2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * gain))
    return ((field - field.mean()) / field.std()).astype(np.float32)


def _rays_earth(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions (3, H, W) in earth axes through every pixel, and the camera centre (3,)."""
    cam = scene.camera
    w, h = cam.image_size_wh
    gx = np.arange(0, w + _GRID_STEP_PX, _GRID_STEP_PX, dtype=float)
    gy = np.arange(0, h + _GRID_STEP_PX, _GRID_STEP_PX, dtype=float)
    xy = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)
    norm = cam.normalized_from_pixels(xy).reshape(gy.size, gx.size, 2).astype(np.float32)
    # The normalised coordinates are smooth in the pixel position: interpolate the coarse grid.
    mx, my = np.meshgrid(np.arange(w, dtype=np.float32) / _GRID_STEP_PX,
                         np.arange(h, dtype=np.float32) / _GRID_STEP_PX)
    nx = cv2.remap(norm[..., 0], mx, my, cv2.INTER_LINEAR)
    ny = cv2.remap(norm[..., 1], mx, my, cv2.INTER_LINEAR)
    R = scene.T_cam_from_earth[:3, :3]
    d_cam = np.stack([nx, ny, np.ones_like(nx)])
    d = np.einsum("ji,jhw->ihw", R.astype(np.float32), d_cam)
    d /= np.linalg.norm(d, axis=0, keepdims=True)
    centre = -R.T @ scene.T_cam_from_earth[:3, 3]
    return d, centre


def surface_image(scene: Scene, seed: int) -> np.ndarray:
    """The image (H, W, 3) float32, RGB in DN, of the surface alone (no vessel).

    Texture octaves finer than a pixel's footprint on the plane are faded out (as a lens
    and a sensor pixel average them), so distant water does not alias into speckle.
    """
    surf = scene.surface
    d, c = _rays_earth(scene)
    s = (surf.level_m - c[2]) / np.where(d[2] < -1e-6, d[2], -1e-6)
    hit = (d[2] < -1e-6) & (s > 0) & (s < _FAR_M)
    s = np.where(hit, s, _FAR_M).astype(np.float32)
    X, Y = c[0] + s * d[0], c[1] + s * d[1]
    cos_in = np.clip(-d[2], 1e-3, 1.0)
    footprint_m = s / scene.camera.fx / cos_in
    rng = np.random.default_rng([int(seed), 0xB6])
    tex = np.zeros_like(X)
    for factor, weight in _OCTAVES:
        texel_m = surf.texture_scale_m * factor / 2
        offs = rng.uniform(0, _TEXTURE_TEXELS, 2)
        # Wind ripples are elongated: stretch the texture along earth y.
        u = ((X / texel_m + offs[0]) % _TEXTURE_TEXELS).astype(np.float32)
        v = ((Y / (2 * texel_m) + offs[1]) % _TEXTURE_TEXELS).astype(np.float32)
        sample = cv2.remap(_periodic_noise(rng), u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        tex += weight * sample * np.exp(-((footprint_m / (surf.texture_scale_m * factor)) ** 2))
    modulation = 1.0 + surf.texture_amplitude * np.clip(tex, -2.5, 2.5) / 2.5
    base = np.asarray(surf.base_rgb, dtype=np.float32)[:, None, None] * modulation
    if surf.sky_rgb is not None:
        fresnel = _R0_WATER + (1 - _R0_WATER) * (1 - cos_in) ** 5
        base += np.asarray(surf.sky_rgb, dtype=np.float32)[:, None, None] * fresnel * modulation
        far = np.asarray(surf.sky_rgb, dtype=np.float32)
    else:
        far = 0.6 * np.asarray(surf.base_rgb, dtype=np.float32)
    out = np.where(hit[None], base, far[:, None, None])
    return np.ascontiguousarray(out.transpose(1, 2, 0), dtype=np.float32)


@dataclass(frozen=True)
class GlintField:
    """Sun glints on ripples around the hull: small bright streaks that drift and twinkle.

    Attributes
    ----------
    xy_m : ndarray (G, 2)
        Positions on the water plane at t = 0, earth x and y, metres.
    drift_m_s : ndarray (G, 2)
        Drift velocity, m/s.
    freq_hz, phase_rad, peak_dn : ndarray (G,)
        ``intensity(t) = peak_dn * max(0, sin(2 pi freq t + phase))**2`` (bright ones saturate).
    length_m, width_m, angle_rad : ndarray (G,)
        Gaussian streak size (1-sigma) on the water and its tilt in the image.
    """

    xy_m: np.ndarray
    drift_m_s: np.ndarray
    freq_hz: np.ndarray
    phase_rad: np.ndarray
    peak_dn: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray
    angle_rad: np.ndarray

    @classmethod
    def around_vessel(cls, scene: Scene, seed: int) -> GlintField:
        """Glints scattered in a band around the vessel's outline at t = 0 (denser close to it)."""
        surf = scene.surface
        g = surf.glint_count
        rng = np.random.default_rng([int(seed), 0x611])
        hulls = [b for b in scene.bodies if b.clip_at_water] or list(scene.bodies)
        pts = np.concatenate([b.vertices_m[:, :2] for b in hulls])
        outline = pts[ConvexHull(pts).vertices]
        edges_n, edges_c = _edge_lines(outline)
        lo, hi = surf.glint_band_m
        box_lo, box_hi = outline.min(axis=0) - hi, outline.max(axis=0) + hi
        chosen = np.empty((0, 2))
        while chosen.shape[0] < g:
            cand = rng.uniform(box_lo, box_hi, (4 * g + 16, 2))
            dist = np.max(cand @ edges_n.T - edges_c, axis=1)
            keep = (dist >= lo) & (dist <= hi) & (rng.random(cand.shape[0]) < np.exp(-(dist - lo) / (0.4 * hi)))
            chosen = np.concatenate([chosen, cand[keep]])
        return cls(
            xy_m=chosen[:g],
            drift_m_s=rng.normal(0.0, 0.01, (g, 2)),
            freq_hz=rng.uniform(0.4, 2.5, g),
            phase_rad=rng.uniform(0, 2 * np.pi, g),
            peak_dn=rng.uniform(100.0, 400.0, g),
            length_m=rng.uniform(0.004, 0.012, g),
            width_m=rng.uniform(0.001, 0.003, g),
            angle_rad=rng.normal(0.0, 0.15, g),
        )

    def draw(self, image: np.ndarray, scene: Scene, t_s: float) -> None:
        """Add the glints at time ``t_s`` to ``image`` (H, W, 3) in place."""
        amp = self.peak_dn * np.clip(np.sin(2 * np.pi * self.freq_hz * t_s + self.phase_rad), 0, None) ** 2
        on = amp > 0.5
        if not np.any(on):
            return
        xy = self.xy_m[on] + self.drift_m_s[on] * t_s
        P = np.column_stack([xy, np.full(xy.shape[0], scene.surface.level_m)])
        Pc = P @ scene.T_cam_from_earth[:3, :3].T + scene.T_cam_from_earth[:3, 3]
        uv = scene.camera.project(Pc)
        f = scene.camera.fx
        sig_l = np.maximum(self.length_m[on] * f / Pc[:, 2], 0.7)
        sig_w = np.maximum(self.width_m[on] * f / Pc[:, 2], 0.5)
        _add_streaks(image, uv, amp[on], sig_l, sig_w, self.angle_rad[on])


def _edge_lines(outline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (E, 2) and offsets (E,) of a counter-clockwise convex polygon's edges."""
    e = np.roll(outline, -1, axis=0) - outline
    n = np.column_stack([e[:, 1], -e[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.sum(n * outline, axis=1)


def _add_streaks(image: np.ndarray, uv: np.ndarray, amp, sig_l, sig_w, ang) -> None:
    """Add elongated white Gaussians (peak ``amp`` DN) centred at pixels ``uv`` (G, 2), in place."""
    h, w, _ = image.shape
    r = int(np.ceil(3 * np.max(sig_l))) + 1
    corner = np.floor(uv).astype(int) - r
    offs = np.arange(2 * r + 2)
    # Window coordinates relative to each centre: (G, n, n) for x and y.
    gx = (corner[:, 0, None] + offs[None, :] - uv[:, 0, None])[:, None, :]
    gy = (corner[:, 1, None] + offs[None, :] - uv[:, 1, None])[:, :, None]
    c, s = np.cos(ang)[:, None, None], np.sin(ang)[:, None, None]
    along, across = c * gx + s * gy, -s * gx + c * gy
    blobs = amp[:, None, None] * np.exp(-0.5 * ((along / sig_l[:, None, None]) ** 2
                                                + (across / sig_w[:, None, None]) ** 2))
    n = offs.size
    for (x0, y0), blob in zip(corner, blobs.astype(image.dtype)):
        xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + n, w), min(y0 + n, h)
        if xb > xa and yb > ya:
            image[ya:yb, xa:xb] += blob[ya - y0:yb - y0, xa - x0:xb - x0, None]
