"""Synthetic clips and still images with their ground truth, written to a folder.

A clip folder holds ``video.mp4`` (H.264, yuv420p, BT.601 limited range), ``camera.json``
(the true camera, distortion included), ``vessel.json``, ``seed.json`` (frame 0, each
visible point off by up to ~2 px as an operator's click would be), ``truth.csv`` (the
motions, status ok everywhere, rms_px 0, n_points = visible target points) and
``truth_points.npz`` (per frame and target point: true pixel position and visibility).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
from av.video.reformatter import Colorspace

from ..formats.camera import write_camera_json
from ..formats.motions import write_motions
from ..formats.seed import Seed, write_seed_json
from ..formats.mesh import write_obj
from ..formats.vessel import write_vessel_json
from .motions import SineMotion, T_earth_from_vessel, random_motion, truth_series
from .render import FrameRenderer, RenderOptions
from .scene import Scene, TargetShift, shifted_scene
from .truth import TruthPoints

__all__ = ["frame_rate", "H264Writer", "BackgroundEncoder", "ClipSummary", "render_clip", "render_static",
           "seed_from_truth"]

_SEED_CLICK_RADIUS_PX = 2.0
_MAX_FPS = 240.0
_AVCOL_SPC_SMPTE170M = 6  # BT.601, the matrix the frames are converted with
_AVCOL_RANGE_MPEG = 1
# libx264's macroblock-tree rate control made repeated encodes of identical small frames
# (<= 320x180) differ here by a few DN; without it the output is bit-identical run to run.
_X264_PARAMS = "no-mbtree=1"


def frame_rate(fps: float) -> Fraction:
    """The exact frame rate of a float fps: 25.0 -> 25, 29.97 -> 2997/100, 30000/1001 stays.

    Raises ValueError unless 0 < fps <= 240.
    """
    f = float(fps)
    if not (0 < f <= _MAX_FPS):
        raise ValueError(f"fps must be in (0, {_MAX_FPS:g}], got {fps}")
    return Fraction(repr(f)).limit_denominator(1001)


class H264Writer:
    """An H.264 (libx264) MP4 writer with exact presentation timestamps ``pts = n / rate``.

    Parameters
    ----------
    path : str or Path
    size_wh : (int, int)
        Frame (width, height); both must be even for yuv420p.
    rate : Fraction
        Frames per second.
    crf : int
    preset : str
    """

    def __init__(self, path, size_wh: tuple[int, int], rate: Fraction, crf: int = 18, preset: str = "veryfast") -> None:
        w, h = size_wh
        if w % 2 or h % 2:
            raise ValueError(f"H.264 yuv420p needs an even width and height, got {w}x{h}")
        self._time_base = 1 / Fraction(rate)
        self._container = av.open(str(path), "w")
        self._stream = self._container.add_stream("libx264", rate=Fraction(rate))
        self._stream.width, self._stream.height = w, h
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(int(crf)), "preset": preset, "x264-params": _X264_PARAMS}
        cc = self._stream.codec_context
        cc.time_base = self._time_base
        cc.colorspace, cc.color_range = _AVCOL_SPC_SMPTE170M, _AVCOL_RANGE_MPEG
        self._n = 0

    def write(self, rgb: np.ndarray) -> None:
        """Encode one RGB frame (H, W, 3) uint8; its pts is the number of frames before it."""
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        yuv = frame.reformat(format="yuv420p", dst_colorspace=Colorspace.ITU601)
        yuv.pts, yuv.time_base = self._n, self._time_base
        for packet in self._stream.encode(yuv):
            self._container.mux(packet)
        self._n += 1

    def close(self) -> None:
        """Flush the encoder and finish the file."""
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()

    def __enter__(self) -> H264Writer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class BackgroundEncoder:
    """Runs an :class:`H264Writer` in a thread, so rendering overlaps encoding.

    ``write`` blocks when ``depth`` frames are waiting (bounded memory); an encoder error
    is raised again in the caller's thread by the next ``write`` or by ``close``.
    """

    def __init__(self, writer: H264Writer, depth: int = 4) -> None:
        self._writer = writer
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="h264-encoder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._writer.write(item)
                except BaseException as err:  # re-raised in the caller's thread
                    self._error = err

    def write(self, rgb: np.ndarray) -> None:
        if self._error is not None:
            raise self._error
        self._queue.put(rgb)

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join()
        self._writer.close()
        if self._error is not None:
            raise self._error

    def __enter__(self) -> BackgroundEncoder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class ClipSummary:
    """What :func:`render_clip` / :func:`render_static` wrote.

    ``fps`` is the clip's frame rate (None for still images); ``render_fps`` counts frames
    rendered and written per second of wall time.
    """

    out_dir: Path
    n_frames: int
    fps: float | None
    size_wh: tuple[int, int]
    elapsed_s: float
    render_fps: float
    files: tuple[str, ...]


def _write_meshes(out: Path, scene: Scene) -> None:
    """The OBJ mesh of every body that stands for a target with a (relative) ``mesh``."""
    meshes = {t.name: t.mesh for t in scene.vessel.targets if t.mesh and "://" not in t.mesh}
    for body in scene.bodies:
        if body.target in meshes:
            write_obj(out / meshes[body.target], body.vertices_m, body.faces)


def seed_from_truth(truth: TruthPoints, frame: int, rng: np.random.Generator) -> Seed:
    """An operator's seed: every visible point, each off by a random <= 2 px (uniform in a disc)."""
    targets: dict[str, dict[str, np.ndarray]] = {}
    for tname, pname, xy, vis in zip(truth.targets, truth.points, truth.xy_px, truth.visible):
        if not vis:
            continue
        r = _SEED_CLICK_RADIUS_PX * np.sqrt(rng.random())
        a = rng.uniform(0, 2 * np.pi)
        targets.setdefault(tname, {})[pname] = xy + r * np.array([np.cos(a), np.sin(a)])
    return Seed(frame=int(frame), targets=targets)


@dataclass(frozen=True)
class _Run:
    """The poses of a clip or a set of stills: times (N,), motions (N, 6), T_earth_from_vessel (N, 4, 4)."""

    t_s: np.ndarray
    motions: np.ndarray
    T_ev: np.ndarray


def _write_truth(out: Path, scene: Scene, run: _Run, truths: list[TruthPoints], meta: dict) -> None:
    """camera.json, vessel.json, truth.csv and truth_points.npz."""
    write_camera_json(out / "camera.json", scene.camera)
    write_vessel_json(out / "vessel.json", scene.vessel)
    _write_meshes(out, scene)
    xy, vis = np.stack([t.xy_px for t in truths]), np.stack([t.visible for t in truths])
    frames = np.arange(len(truths))
    write_motions(out / "truth.csv", truth_series(run.t_s, frames, run.motions, vis.sum(axis=1), meta))
    np.savez_compressed(
        out / "truth_points.npz", t_s=run.t_s, frame=frames,
        targets=np.array(truths[0].targets), points=np.array(truths[0].points), xy_px=xy, visible=vis,
        T_cam_from_vessel=scene.T_cam_from_earth[None] @ run.T_ev, T_cam_from_earth=scene.T_cam_from_earth,
    )


def _render_video(renderer: FrameRenderer, run: _Run, path: Path, rate: Fraction,
                  progress: Callable[[int, int], None] | None,
                  shifted: tuple[float, FrameRenderer] | None = None) -> list[TruthPoints]:
    """Render and encode every frame (encoding in a thread); returns the truth of each.

    ``shifted = (at_s, renderer)``: frames from ``at_s`` on come from that renderer (a
    target knocked out of place).
    """
    opt = renderer.options
    w, h = renderer.scene.camera.image_size_wh
    buf = np.empty((h, w, 3), np.float32)
    truths = []
    with BackgroundEncoder(H264Writer(path, (w, h), rate, opt.crf, opt.preset)) as video:
        for k, (t, T) in enumerate(zip(run.t_s, run.T_ev)):
            r = shifted[1] if shifted is not None and t >= shifted[0] else renderer
            video.write(r.finish(r.render(T, t, out=buf), k))
            truths.append(r.truth(T))
            if progress is not None:
                progress(k + 1, len(run.t_s))
    return truths


def render_clip(scene: Scene, out_dir, duration_s: float = 10.0, fps: float = 25.0, *,
                motion: SineMotion | None = None, options: RenderOptions = RenderOptions(),
                progress: Callable[[int, int], None] | None = None,
                shift: TargetShift | None = None) -> ClipSummary:
    """Render a clip of the scene moving with ``motion`` and write it with its ground truth.

    Parameters
    ----------
    scene : Scene
    out_dir : str or Path
        Created if needed; existing files of the same names are replaced.
    duration_s : float
        Length; frames at t = n / fps for n = 0 .. floor(duration_s * fps) - 1 (at least 1).
    fps : float
        Frame rate (e.g. 25.0 or 29.97), kept exact (see :func:`frame_rate`).
    motion : SineMotion, optional
        Defaults to ``random_motion(options.seed)``.
    options : RenderOptions
    progress : callable(done, total), optional
    shift : TargetShift, optional
        A target knocked out of place during the clip; vessel.json keeps its declared
        position, truth_points.npz has where its points really are.
    """
    rate = frame_rate(fps)
    if not (duration_s > 0):
        raise ValueError(f"duration_s must be > 0, got {duration_s}")
    n = max(1, int(np.floor(float(duration_s) * rate + 1e-9)))
    t_s = np.array([float(Fraction(k) / rate) for k in range(n)])
    motions = (motion if motion is not None else random_motion(options.seed)).at(t_s)
    run = _Run(t_s, motions, T_earth_from_vessel(motions))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    shifted = None if shift is None else (float(shift.at_s), FrameRenderer(shifted_scene(scene, shift), options))
    truths = _render_video(FrameRenderer(scene, options), run, out / "video.mp4", rate, progress, shifted)
    meta = {"source": "vesselmotion synth (ground truth)", "seed": options.seed, "scale": "model"}
    if shift is not None:
        meta["shift"] = (f"{shift.target} moved by {', '.join(f'{1000 * v:g}' for v in shift.offset_m)} mm "
                         f"from t = {shift.at_s:g} s")
    _write_truth(out, scene, run, truths, meta)
    write_seed_json(out / "seed.json", seed_from_truth(truths[0], 0, np.random.default_rng([options.seed, 0x5EED])))
    elapsed = time.perf_counter() - start
    files = ("video.mp4", "camera.json", "vessel.json", "seed.json", "truth.csv", "truth_points.npz")
    return ClipSummary(out, n, float(rate), scene.camera.image_size_wh, elapsed, n / elapsed, files)


def render_static(scene: Scene, poses, out_dir, options: RenderOptions = RenderOptions(),
                  progress: Callable[[int, int], None] | None = None) -> ClipSummary:
    """One lossless PNG per vessel pose, with the truth (for static accuracy tests).

    Parameters
    ----------
    scene : Scene
    poses : array-like (N, 6)
        surge, sway, heave [m], roll, pitch, yaw [deg] of the vessel in earth axes.
    out_dir : str or Path
        Receives ``image_0000.png`` ..., ``truth.csv`` (t = image index, s),
        ``truth_points.npz``, ``camera.json`` and ``vessel.json``.
    options : RenderOptions
        crf and preset are not used (PNG is lossless).
    progress : callable(done, total), optional
    """
    P = np.asarray(poses, dtype=float)
    if P.size == 0:
        raise ValueError("render_static needs at least one pose (surge, sway, heave, roll, pitch, yaw)")
    if P.ndim != 2 or P.shape[1] != 6 or not np.all(np.isfinite(P)):
        raise ValueError(f"poses must be finite with shape (N, 6), got {P.shape}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    renderer = FrameRenderer(scene, options)
    run = _Run(np.arange(P.shape[0], dtype=float), P, T_earth_from_vessel(P))
    truths, files = [], []
    for k, T in enumerate(run.T_ev):
        rgb = renderer.finish(renderer.render(T, 0.0), k)
        name = f"image_{k:04d}.png"
        if not cv2.imwrite(str(out / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
            raise OSError(f"could not write {out / name}")
        files.append(name)
        truths.append(renderer.truth(T))
        if progress is not None:
            progress(k + 1, P.shape[0])
    meta = {"source": "vesselmotion synth --static (ground truth)", "seed": options.seed,
            "t": "image index (static images)"}
    _write_truth(out, scene, run, truths, meta)
    elapsed = time.perf_counter() - start
    files += ["camera.json", "vessel.json", "truth.csv", "truth_points.npz"]
    return ClipSummary(out, P.shape[0], None, scene.camera.image_size_wh, elapsed, P.shape[0] / elapsed, tuple(files))
