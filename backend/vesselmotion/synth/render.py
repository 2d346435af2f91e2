"""Rendering one frame of a scene with its ground truth.

Per frame: every convex body is moved with the vessel's pose, cut at the water line
(hull), back faces are culled, the edges of each front face are split in 3-D into pieces
that project to at most ``max_segment_px`` and every piece end is projected with the true
camera (``CameraModel.project``, lens distortion included), so straight edges come out
properly curved. Bodies are painted far to near (painter's order, lowest layer first),
each with exact area coverage (:mod:`.raster`). Then optics and sensor: Gaussian blur,
Gaussian read noise plus shot noise, 8-bit quantisation.

The order of blur and pixel integration matters at the hundredth of a pixel. A camera's
optics blur the scene *before* its pixels integrate it; by default the blur is applied to
the exactly integrated pixels instead, which samples the blurred edge too coarsely and
moves a sub-pixel edge measurement by up to +-0.02 px with the edge's position in its pixel
(1-D, sigma 0.7 px). ``RenderOptions.supersample`` = S > 1 renders the bodies' neighbourhood
at S x S sub-pixels, blurs there with S times the sigma and averages each S x S block into
its pixel: optics, then integration (+-0.003 px at S = 2). The background is the same in
both (it is drawn per pixel; it is sampled to sub-pixels as constant over each pixel).

Pixel values are linear in scene radiance (a machine-vision camera without gamma), so a
pixel half covered by an edge is exactly halfway between the two sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .background import GlintField, surface_image
from .raster import paint_polygons
from .scene import Body, Scene
from .truth import TruthPoints, truth_points

__all__ = ["RenderOptions", "FrameRenderer", "densify_and_project"]

_NEAR_M = 0.01  # nearest distance in front of the camera a body may reach
_X264_PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow")


@dataclass(frozen=True)
class RenderOptions:
    """How a clip or image is rendered.

    Attributes
    ----------
    seed : int
        Seeds every random draw (motions, texture, glints, noise, seed clicks).
    glints : bool
        Moving specular glints on the water.
    contrast : float
        Scales every value's distance from mid-grey (128 DN); 1 = as lit, < 1 = hazy.
    noise_sigma_dn : float
        Gaussian read noise, DN (1-sigma).
    shot_noise_gain : float
        Shot-noise variance per DN of signal (DN); 0 = none.
    blur_sigma_px : float
        Optical blur (Gaussian sigma, pixels); 0 = none.
    crf : int
        H.264 constant rate factor (0 lossless .. 51).
    preset : str
        libx264 speed preset. "veryfast" needs ~40 ms of CPU per 1080p frame; at crf 18
        its decoded luma differs from the rendered frames by about the same rms as
        "medium"'s (measured 1.4-1.5 DN, mostly sensor noise the encoder removed).
    max_segment_px : float
        Longest projected piece of a polygon edge (curvature from lens distortion).
    supersample : int
        1: the blur is applied to the integrated pixels. S = 2..8: the bodies and the
        pixels around them are rendered at S x S sub-pixels, blurred there and then
        integrated, as a camera's optics and pixels do (module docstring); each frame's
        region around the bodies costs S^2 times as much.
    """

    seed: int = 1
    glints: bool = True
    contrast: float = 1.0
    noise_sigma_dn: float = 1.5
    shot_noise_gain: float = 0.02
    blur_sigma_px: float = 0.7
    crf: int = 18
    preset: str = "veryfast"
    max_segment_px: float = 1.0
    supersample: int = 1

    def __post_init__(self) -> None:
        if not (self.contrast > 0):
            raise ValueError(f"contrast must be > 0, got {self.contrast}")
        if self.noise_sigma_dn < 0 or self.shot_noise_gain < 0 or self.blur_sigma_px < 0:
            raise ValueError("noise_sigma_dn, shot_noise_gain and blur_sigma_px must be >= 0")
        if not (0 <= int(self.crf) <= 51):
            raise ValueError(f"crf must be an integer 0..51, got {self.crf}")
        if self.preset not in _X264_PRESETS:
            raise ValueError(f"preset must be one of {_X264_PRESETS}, got {self.preset!r}")
        if not (0 < self.max_segment_px <= 4):
            raise ValueError(f"max_segment_px must be in (0, 4], got {self.max_segment_px}")
        if isinstance(self.supersample, bool) or self.supersample not in range(1, 9):
            raise ValueError(f"supersample must be an integer 1..8, got {self.supersample!r}")


def densify_and_project(poly_cam_m: np.ndarray, camera, max_segment_px: float) -> np.ndarray:
    """Project a closed 3-D polygon (M, 3) in camera axes to a finely split image ring (K, 2).

    Each edge is split evenly in 3-D so that its pieces project to at most
    ``max_segment_px``; every piece end is projected with lens distortion.
    """
    ends = camera.project(poly_cam_m)
    chord_px = np.linalg.norm(np.roll(ends, -1, axis=0) - ends, axis=1)
    # Distortion bends an edge: its arc exceeds the chord a little; 1.25 covers that.
    n = np.maximum(1, np.ceil(1.25 * chord_px / max_segment_px)).astype(np.int64)
    start = np.repeat(np.arange(poly_cam_m.shape[0]), n)
    frac = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    frac = frac / np.repeat(n, n)
    a = poly_cam_m[start]
    b = np.roll(poly_cam_m, -1, axis=0)[start]
    return camera.project(a + frac[:, None] * (b - a))


#: Native pixels around the bodies rendered at sub-pixels (``supersample`` > 1), and the
#: outer part of them dropped after the blur (it saw the blur's reflected border): the seam
#: where the background's two blurs meet stays 24 - 8 = 16 px from any body's edge.
_SS_MARGIN_PX = 24
_SS_DROP_PX = 8


def _clip_above(poly: np.ndarray, z_level: float) -> np.ndarray:
    """The part (M', 3) of a convex polygon (M, 3) with z >= z_level (Sutherland-Hodgman)."""
    out = []
    dist = poly[:, 2] - z_level
    for i in range(poly.shape[0]):
        j = (i + 1) % poly.shape[0]
        if dist[i] >= 0:
            out.append(poly[i])
        if (dist[i] >= 0) != (dist[j] >= 0):
            out.append(poly[i] + (dist[i] / (dist[i] - dist[j])) * (poly[j] - poly[i]))
    return np.array(out).reshape(-1, 3)


class FrameRenderer:
    """Renders frames of one scene; the background is computed once and cached.

    Parameters
    ----------
    scene : Scene
    options : RenderOptions
    """

    def __init__(self, scene: Scene, options: RenderOptions = RenderOptions()) -> None:
        self.scene = scene
        self.options = options
        self._background = surface_image(scene, options.seed)
        wants_glints = options.glints and scene.surface.glint_count > 0
        self._glints = GlintField.around_vessel(scene, options.seed) if wants_glints else None
        self._R_ce = scene.T_cam_from_earth[:3, :3]
        self._t_ce = scene.T_cam_from_earth[:3, 3]
        self._eye_earth = -self._R_ce.T @ self._t_ce
        self._scratch: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # The last render's bodies at sub-pixels: (x0, y0, patch), for finish (supersample > 1).
        self._fine: tuple[int, int, np.ndarray] | None = None

    def render(self, T_earth_from_vessel: np.ndarray, t_s: float, out: np.ndarray | None = None) -> np.ndarray:
        """The ideal image (H, W, 3) float32, RGB, linear DN, before optics and sensor.

        Parameters
        ----------
        T_earth_from_vessel : ndarray (4, 4)
            The vessel's pose.
        t_s : float
            Time (moves the glints), s.
        out : ndarray (H, W, 3) float32, optional
            Buffer to render into (reusing one saves allocating a frame per call).
        """
        if out is None:
            img = self._background.copy()
        else:
            img = out
            np.copyto(img, self._background)
        if self._glints is not None:
            self._glints.draw(img, self.scene, t_s)
        R_ev, t_ev = T_earth_from_vessel[:3, :3], T_earth_from_vessel[:3, 3]
        painted = []
        for body in self.scene.bodies:
            rings, colours, depth = self._front_faces(body, R_ev, t_ev)
            if rings:
                painted.append((body.layer, -depth, rings, colours))
        order = sorted(painted, key=lambda p: (p[0], p[1]))
        self._fine = self._fine_patch(img, order) if self.options.supersample > 1 else None
        for _, _, rings, colours in order:
            paint_polygons(img, rings, colours)
        return img

    def _fine_patch(self, img: np.ndarray, order) -> tuple[int, int, np.ndarray] | None:
        """The bodies' neighbourhood at S x S sub-pixels: the unpainted image there, each
        pixel's value on all its sub-pixels, with the bodies painted at sub-pixel coverage."""
        if not order:
            return None
        h, w = img.shape[:2]
        pts = np.concatenate([r for _, _, rings, _ in order for r in rings])
        x0, y0 = np.floor(pts.min(axis=0)).astype(int) - _SS_MARGIN_PX
        x1, y1 = np.ceil(pts.max(axis=0)).astype(int) + _SS_MARGIN_PX + 1
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            return None
        S = self.options.supersample
        patch = np.repeat(np.repeat(img[y0:y1, x0:x1], S, axis=0), S, axis=1)
        # Pixel (x, y) is the square [x - 0.5, x + 0.5]; its sub-pixel i (of S) is centred
        # at x - 0.5 + (i + 0.5) / S, so a pixel coordinate x is S (x - x0 + 0.5) - 0.5 there.
        origin = np.array([x0, y0], dtype=float)
        for _, _, rings, colours in order:
            paint_polygons(patch, [S * (r - origin + 0.5) - 0.5 for r in rings], colours)
        return int(x0), int(y0), patch

    def _front_faces(self, body: Body, R_ev: np.ndarray, t_ev: np.ndarray) -> tuple[list, np.ndarray, float]:
        """Image rings, colours (n, 3) and centroid distance (m) of a body's visible faces."""
        V_e = body.vertices_m @ R_ev.T + t_ev
        n_e = body.normals @ R_ev.T
        colours = self.scene.lighting.shade(body.albedo_rgb, n_e)
        level = self.scene.surface.level_m
        rings, cols = [], []
        for k, face in enumerate(body.faces):
            poly = V_e[list(face)]
            if body.clip_at_water:
                poly = _clip_above(poly, level)
                if poly.shape[0] < 3:
                    continue
            if n_e[k] @ (poly[0] - self._eye_earth) >= 0:
                continue  # back face
            poly_c = poly @ self._R_ce.T + self._t_ce
            if np.any(poly_c[:, 2] < _NEAR_M):
                raise ValueError(f"body {body.name!r} reaches behind the camera; move the camera back")
            rings.append(densify_and_project(poly_c, self.scene.camera, self.options.max_segment_px))
            cols.append(colours[k])
        depth = float(np.linalg.norm(V_e.mean(axis=0) - self._eye_earth))
        return rings, np.array(cols).reshape(-1, 3), depth

    def finish(self, img: np.ndarray, frame_index: int) -> np.ndarray:
        """Optics and sensor: contrast, blur, noise, 8-bit; returns RGB (H, W, 3) uint8.

        ``img`` (H, W, 3) float32 is used as scratch space (its content is lost). Noise
        is seeded by the options' seed and ``frame_index``, so a frame renders identically
        every time. With ``supersample`` > 1, ``img`` must be the latest :meth:`render`'s
        image: the bodies' sub-pixel patch that render kept is integrated into it here.
        """
        opt = self.options
        if opt.contrast != 1.0:
            cv2.addWeighted(img, opt.contrast, img, 0.0, 128.0 * (1.0 - opt.contrast), dst=img)
        # Full-frame float buffers are reused: allocating fresh ones costs page faults.
        if self._scratch is None or self._scratch[0].shape != img.shape:
            self._scratch = (np.empty_like(img), np.empty_like(img), np.empty_like(img))
        blurred, std, noise = self._scratch
        if opt.blur_sigma_px > 0:
            cv2.GaussianBlur(img, (0, 0), opt.blur_sigma_px, dst=blurred, borderType=cv2.BORDER_REFLECT)
        else:
            np.copyto(blurred, img)
        if self._fine is not None:
            self._optics_then_pixels(blurred, *self._fine)
            self._fine = None
        if opt.noise_sigma_dn > 0 or opt.shot_noise_gain > 0:
            # Variance read^2 + gain * signal per value (Gaussian read noise + shot noise).
            cv2.max(blurred, 0.0, dst=std)
            cv2.addWeighted(std, opt.shot_noise_gain, std, 0.0, opt.noise_sigma_dn ** 2, dst=std)
            cv2.sqrt(std, dst=std)
            # OpenCV's generator is ~3x faster than numpy's; it is per thread, seeded per frame.
            state = np.random.SeedSequence([int(opt.seed), int(frame_index), 0x401]).generate_state(1)[0]
            cv2.setRNGSeed(int(state) & 0x7FFFFFFF)
            # One channel: on a 3-channel array randn would take (1, 0, 0) as per-channel sigma.
            cv2.randn(noise.reshape(img.shape[0], -1), 0.0, 1.0)
            cv2.multiply(noise, std, dst=noise)
            cv2.add(blurred, noise, dst=blurred)
        # Round to nearest and saturate at 255; the max removes negatives, which
        # convertScaleAbs would otherwise mirror.
        cv2.max(blurred, 0.0, dst=blurred)
        return cv2.convertScaleAbs(blurred)

    def _optics_then_pixels(self, blurred: np.ndarray, x0: int, y0: int, patch: np.ndarray) -> None:
        """Blur the sub-pixel patch, integrate it into pixels and put its inner part into
        ``blurred`` (the whole frame, blurred per pixel), in place."""
        opt, S = self.options, self.options.supersample
        if opt.contrast != 1.0:
            cv2.addWeighted(patch, opt.contrast, patch, 0.0, 128.0 * (1.0 - opt.contrast), dst=patch)
        if opt.blur_sigma_px > 0:
            patch = cv2.GaussianBlur(patch, (0, 0), S * opt.blur_sigma_px, borderType=cv2.BORDER_REFLECT)
        ph, pw = patch.shape[0] // S, patch.shape[1] // S
        pixels = patch.reshape(ph, S, pw, S, -1).mean(axis=(1, 3), dtype=np.float64).astype(blurred.dtype)
        h, w = blurred.shape[:2]
        # Keep the inner part: the patch's outer pixels saw the blur's reflected border.
        # Where the patch reaches the frame's border, the frame's blur reflects there too.
        a = _SS_DROP_PX if y0 > 0 else 0
        b = _SS_DROP_PX if x0 > 0 else 0
        c = ph - (_SS_DROP_PX if y0 + ph < h else 0)
        d = pw - (_SS_DROP_PX if x0 + pw < w else 0)
        if c > a and d > b:
            blurred[y0 + a:y0 + c, x0 + b:x0 + d] = pixels[a:c, b:d]

    def truth(self, T_earth_from_vessel: np.ndarray) -> TruthPoints:
        """True pixel positions and visibility of every target point for a vessel pose."""
        return truth_points(self.scene, T_earth_from_vessel)
