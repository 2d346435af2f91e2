"""``vesselmotion bench verification``: the source study's static tests (its Tables 1-6), rendered.

One 80 mm cube alone, seen obliquely by one camera, is displaced by 10, 50, 150, 500 and
1500 mm in surge, sway and heave (each separately) and rotated by 15, 30 and 45 deg in roll,
pitch and yaw. Every pose, and the reference pose (all zero), is rendered as a still image;
**each image is measured on its own**, as the study measured its photographs: unaided
detection (:func:`~vesselmotion.vision.detect_cuboid.detect_vessel`, the camera's viewing
side declared) -> :meth:`VesselTracker.initialise <vesselmotion.vision.tracker.VesselTracker.initialise>`
(sub-pixel edge-fitted corners) -> the configured solver's pose. The motions are that pose
relative to the reference image's pose (:func:`~vesselmotion.motion.poses.motions_from_poses`);
the truth is the commanded pose. A refusal at any step is a failed row, never a number.

The set-up (:class:`VerificationSetup`) is ``single_cube_scene`` re-aimed, chosen so that the
test is well posed for a symmetric cube and the cube stays fully in view:

- A cube has no front: the detector names its corners from the declared viewing side
  ("starboard bow"), so the camera must stay clearly inside that quadrant of the cube's own
  axes in every test pose, and at least two faces must stay wide enough to be found. With
  the camera 20 deg off the cube's +x axis towards -y, 32 deg above the horizontal, this
  holds (by >= 11 deg) for roll to -45, pitch to +45 and yaw to +45 deg: rotations are
  applied in those directions. (``single_cube_scene``'s 45 deg azimuth puts the camera
  exactly abeam after a 45 deg yaw: there the cube looks the same for two labellings.)
- 1500 mm displacements must stay in the image: the camera is 3.25 m from the cube's
  reference position and aimed at ``aim_m``, off the cube, so that the cube at the
  reference position and at the end of each 1.5 m move fits in the 1920x1080 frame (the
  cube spans ~50 px). Surge is applied towards -x (away from the camera), sway towards +y,
  heave upwards (the cube cannot go through the floor).
- The light comes from high above (``light_direction``) so that the top face is clearly
  brighter than the sides in every pose: with the default sun two faces of some rotated
  poses are equally lit and merge into one region.

:func:`in_frame` checks that every pose keeps all 8 corners inside the image; a pose that
does not is marked in the table.

A solver may be measured with a background plate (``run_verification``'s ``with_plate``, the
CLI's ``+plate`` rows): the floor rendered without the cube, with its own sensor noise, as
many frames as a pose has, averaged, as a laboratory films its basin with the model out of
view and hands it to ``process --background``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, replace
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from ..errors import TrackingError
from ..motion.poses import motions_from_poses
from ..motion.rotations import mean_rotation
from ..motion.series import DOFS
from ..motion.transforms import invert_transform
from ..synth.motions import T_earth_from_vessel
from ..synth.presets import FLOOR_TEXTURE, look_at, single_cube_scene
from ..synth.render import FrameRenderer, RenderOptions
from ..synth.scene import Scene
from ..synth.truth import truth_points
from ..synth.writer import H264Writer, render_static, seed_from_truth
from ..vision.camera import CameraModel
from ..vision.detect_cuboid import DetectConfig, LabellingConfig, detect_vessel
from ..vision.pose import SolverConfig
from ..vision.tracker import TrackerConfig, VesselTracker

__all__ = ["DISPLACEMENTS_M", "ROTATIONS_DEG", "STUDY_ERROR_PERCENT", "DIRECTIONS", "StaticCase", "static_cases",
           "VerificationSetup", "verification_scene", "in_frame", "ImageResult", "measure_image", "CaseResult",
           "case_results", "SolverReport", "run_verification", "format_report"]

DISPLACEMENTS_M = (0.010, 0.050, 0.150, 0.500, 1.500)
ROTATIONS_DEG = (15.0, 30.0, 45.0)
#: The study's % errors of the moved axis (its Tables 1-6); it gives no sway row.
STUDY_ERROR_PERCENT = {
    "surge": (9.80, 4.90, 0.95, 0.28, 0.50), "sway": None, "heave": (50.10, 8.26, 1.03, 0.04, 0.21),
    "roll": (0.07, 1.03, 0.91), "pitch": (3.00, 1.23, 0.18), "yaw": (0.40, 0.60, 0.38),
}
#: Sign of each test motion (module docstring: the directions in which the set-up is well posed).
DIRECTIONS = {"surge": -1.0, "sway": 1.0, "heave": 1.0, "roll": -1.0, "pitch": 1.0, "yaw": 1.0}
#: Issue 4's static-test targets.
TARGET_MM_AT_10MM = 0.2
TARGET_PERCENT_FROM_150MM = 0.1
TARGET_DEG = 0.05
#: The tilt of a rotated cube's vertical edges in the image reaches ~50 deg at 45 deg of roll.
_MAX_TILT_DEG = 60.0


@dataclass(frozen=True)
class StaticCase:
    """One static test: ``dof`` moved by ``true_value`` (m or deg, signed), the others zero."""

    dof: str
    true_value: float
    study_percent: float | None = None

    def __post_init__(self) -> None:
        if self.dof not in DOFS:
            raise ValueError(f"dof must be one of {DOFS}, got {self.dof!r}")
        if not (np.isfinite(self.true_value) and self.true_value != 0):
            raise ValueError(f"a static test moves its axis: true_value must be finite and non-zero, "
                             f"got {self.true_value}")

    @property
    def axis(self) -> int:
        return DOFS.index(self.dof)

    @property
    def is_rotation(self) -> bool:
        return self.axis >= 3

    @property
    def pose(self) -> np.ndarray:
        """surge, sway, heave [m], roll, pitch, yaw [deg] (6,)."""
        p = np.zeros(6)
        p[self.axis] = self.true_value
        return p


def static_cases(displacements_m=DISPLACEMENTS_M, rotations_deg=ROTATIONS_DEG) -> tuple[StaticCase, ...]:
    """The study's tests: each displacement on surge, sway, heave, then each rotation on roll, pitch, yaw.

    Magnitudes are given positive; each axis is moved in its ``DIRECTIONS`` sign. The study's
    % error is attached where the magnitude is one of the study's.
    """
    out = []
    for dofs, values, table in ((DOFS[:3], displacements_m, DISPLACEMENTS_M), (DOFS[3:], rotations_deg, ROTATIONS_DEG)):
        for dof in dofs:
            study = STUDY_ERROR_PERCENT[dof]
            for v in values:
                known = study is not None and any(np.isclose(v, table))
                pct = study[int(np.argmin(np.abs(np.subtract(table, v))))] if known else None
                out.append(StaticCase(dof, DIRECTIONS[dof] * abs(float(v)), pct))
    return tuple(out)


@dataclass(frozen=True)
class VerificationSetup:
    """The rendered set-up (module docstring). Lengths in metres, angles in degrees.

    ``codec`` "png" writes lossless stills; "h264" also encodes them as a clip, one frame
    per pose (crf ``crf``), and measures the decoded frames, as from a camera's stream.
    ``frames_per_pose`` > 1 renders that many frames of each still pose (each with its own
    sensor noise, as a short video of the model held still) and measures the mean of their
    poses; 1 (the default) measures one image per pose, as the study did its photographs.
    With several frames each row also reports the sensor noise left in its error (the
    standard error of the means, from the frames' spread): an error well above it is a bias
    of the measurement, which more frames would not remove.
    ``supersample`` (the renderer's :class:`~vesselmotion.synth.render.RenderOptions`):
    2, the default, blurs the cube's neighbourhood at 2 x 2 sub-pixels before integrating it
    into pixels, as a camera's optics and pixels do; 1 blurs the integrated pixels (the
    benchmark clips' renderer), which biases an edge by up to +-0.02 px with its sub-pixel
    phase: at the 0.004 px that 0.2 mm of a 10 mm move is here, the renderer's own error.
    ``floor_texture``: the relative brightness modulation of the floor's texture
    (:class:`~vesselmotion.synth.scene.Surface` ``texture_amplitude``; the default is
    ``single_cube_scene``'s, :data:`~vesselmotion.synth.presets.FLOOR_TEXTURE`; 0 is a
    plain floor). The texture beside the cube's silhouettes adds gradients to its edges'
    profiles, and on this set-up it is the static errors' largest source.
    ``seed_refused``: an image the detector refuses (e.g. two faces that fit two labellings
    equally) is measured from an operator's seed instead, as the study's corners were
    picked, and its row says "seeded"; False leaves it a failed row.
    """

    resolution_wh: tuple[int, int] = (1920, 1080)
    size_m: float = 0.08
    distance_m: float = 3.25
    elevation_deg: float = 32.0
    azimuth_deg: float = 20.0
    aim_m: tuple[float, float, float] = (0.5, 0.9, 0.75)
    light_direction: tuple[float, float, float] = (0.03, -0.17, 0.98)
    seed: int = 1
    codec: str = "png"
    crf: int = 18
    viewing_side: str = "starboard bow"
    frames_per_pose: int = 1
    seed_refused: bool = True
    supersample: int = 2
    floor_texture: float = FLOOR_TEXTURE

    def __post_init__(self) -> None:
        if self.codec not in ("png", "h264"):
            raise ValueError(f"codec must be 'png' or 'h264', got {self.codec!r}")
        RenderOptions(seed=self.seed, supersample=self.supersample)  # refuses a bad supersample now
        if int(self.frames_per_pose) < 1:
            raise ValueError(f"frames_per_pose must be >= 1, got {self.frames_per_pose}")
        if not (0.0 <= float(self.floor_texture) < 1.0):
            raise ValueError(f"floor_texture must be in [0, 1), got {self.floor_texture}")
        object.__setattr__(self, "resolution_wh", tuple(int(v) for v in self.resolution_wh))
        object.__setattr__(self, "aim_m", tuple(float(v) for v in self.aim_m))
        object.__setattr__(self, "light_direction", tuple(float(v) for v in self.light_direction))

    def describe(self) -> str:
        w, h = self.resolution_wh
        codec = "PNG (lossless)" if self.codec == "png" else f"H.264 crf {self.crf}"
        per = ("one image per pose" if self.frames_per_pose == 1
               else f"mean pose of {self.frames_per_pose} frames per pose (still video)")
        return (f"{w}x{h} {codec}, {per}; one {self.size_m * 1000:.0f} mm cube alone; camera {self.distance_m:g} m away, "
                f"{self.elevation_deg:g} deg up, {self.azimuth_deg:g} deg off +x towards -y; render seed {self.seed}; "
                + (f"floor texture {self.floor_texture:g}; " if self.floor_texture > 0 else "plain floor; ")
                + (f"optics blur at {self.supersample}x{self.supersample} sub-pixels, then pixel integration"
                   if self.supersample > 1 else "blur applied to the integrated pixels"))


def verification_scene(setup: VerificationSetup) -> Scene:
    """``single_cube_scene`` with the camera aimed at ``setup.aim_m``, the light from
    ``light_direction`` and the floor's texture ``floor_texture``."""
    scene = single_cube_scene(setup.resolution_wh, setup.size_m, setup.distance_m, setup.elevation_deg,
                              setup.azimuth_deg)
    el, az = np.radians(setup.elevation_deg), np.radians(setup.azimuth_deg)
    eye = setup.distance_m * np.array([np.cos(el) * np.cos(az), -np.cos(el) * np.sin(az), np.sin(el)])
    lighting = replace(scene.lighting, direction_earth=setup.light_direction)
    surface = replace(scene.surface, texture_amplitude=float(setup.floor_texture))
    return replace(scene, T_cam_from_earth=look_at(eye, np.array(setup.aim_m)), lighting=lighting, surface=surface)


def in_frame(scene: Scene, poses) -> np.ndarray:
    """(N,) bool: every target point of the pose projects inside the image (poses (N, 6), m and deg)."""
    w, h = scene.camera.image_size_wh
    out = []
    for T in T_earth_from_vessel(np.asarray(poses, dtype=float).reshape(-1, 6)):
        xy = truth_points(scene, T).xy_px
        out.append(bool(np.all((xy >= 0) & (xy <= [w - 1, h - 1]))))
    return np.array(out, dtype=bool)


@dataclass(frozen=True)
class ImageResult:
    """One image measured by one solver: ``status`` "ok" with a pose, or why not (``reason``).

    ``sem`` (6,) m and deg, for a pose averaged over frames (:func:`mean_result`): the standard
    error of that mean pose, as motions, from the frames' spread; None for a single image.
    """

    status: str
    T_cam_from_vessel: np.ndarray | None = None
    n_points: int = 0
    rms_px: float = float("nan")
    reason: str = ""
    seeded: bool = False
    sem: np.ndarray | None = None

    def __post_init__(self) -> None:
        if (self.status == "ok") != (self.T_cam_from_vessel is not None):
            raise ValueError("an ok image result has a pose and a failed one has none")


def measure_image(image: np.ndarray | None, camera: CameraModel, vessel,
                  solvers: dict[str, SolverConfig | TrackerConfig], detect: DetectConfig,
                  seed_targets: dict | None = None, backgrounds: dict | None = None) -> dict[str, ImageResult]:
    """Measure one image on its own with each solver: unaided detection, then tracker initialisation.

    ``solvers`` maps a label to a :class:`SolverConfig` (default tracking) or a whole
    :class:`TrackerConfig` (e.g. with the model-based refinement); ``image`` None
    (undecodable) fails every solver. ``seed_targets`` (``{target: {point: (x, y)}}``, an
    operator's clicks): used when the detector refuses the image, as an operator would seed
    it; such results are marked ``seeded``. ``backgrounds``, optional: label -> a background
    plate (the scene without the cube) for the solvers measured with one.
    """
    if image is None:
        return {label: ImageResult("decode_error", reason="the frame could not be decoded") for label in solvers}
    seeded = False
    try:
        targets = detect_vessel(image, camera, vessel, detect).targets
    except TrackingError as err:
        if seed_targets is None:
            return {label: ImageResult("refused", reason=f"detection: {err}") for label in solvers}
        targets, seeded = seed_targets, True
    out = {}
    for label, solver in solvers.items():
        try:
            config = solver if isinstance(solver, TrackerConfig) else TrackerConfig(solver=solver)
            m = VesselTracker(camera, vessel, config, (backgrounds or {}).get(label)).initialise(image, targets)
        except TrackingError as err:
            out[label] = ImageResult("lost", reason=f"tracker: {err}", seeded=seeded)
            continue
        if m.status != "ok":
            out[label] = ImageResult(m.status, None, m.n_points, m.rms_px, f"{label}: {m.status}", seeded)
        else:
            out[label] = ImageResult("ok", m.T_cam_from_vessel, m.n_points, m.rms_px, seeded=seeded)
    return out


def mean_result(results: list[ImageResult]) -> ImageResult:
    """One still pose measured in several frames: the mean of their poses (translation mean,
    chordal rotation mean), with its standard error (``sem``: the frames' poses as motions
    relative to the mean, their standard deviation over the square root of their number).
    Refused unless more than half of the frames were measured."""
    ok = [r for r in results if r.status == "ok"]
    if len(results) == 1:
        return results[0]
    if 2 * len(ok) <= len(results):
        first = next(r for r in results if r.status != "ok")
        return replace(first, reason=f"{len(results) - len(ok)} of {len(results)} frames failed; first: {first.reason}")
    T = np.eye(4)
    T[:3, :3] = mean_rotation(np.array([r.T_cam_from_vessel[:3, :3] for r in ok]))
    T[:3, 3] = np.mean([r.T_cam_from_vessel[:3, 3] for r in ok], axis=0)
    sem = None
    if len(ok) >= 2:
        spread = motions_from_poses(np.array([r.T_cam_from_vessel for r in ok]), T)
        sem = spread.std(axis=0, ddof=1) / np.sqrt(len(ok))
    return ImageResult("ok", T, int(round(np.mean([r.n_points for r in ok]))), float(np.mean([r.rms_px for r in ok])),
                       seeded=any(r.seeded for r in ok), sem=sem)


@dataclass(frozen=True)
class CaseResult:
    """One static test's outcome. ``measured`` (6,) in m and deg, None when the test failed.

    ``noise`` (m or deg): the standard error of ``error`` that the frames' sensor noise leaves
    in the averaged poses of this case and of the reference (combined); None when either is a
    single image. An error much larger than it is a bias, which more frames would not remove.
    """

    case: StaticCase
    status: str
    measured: np.ndarray | None
    in_frame: bool = True
    n_points: int = 0
    rms_px: float = float("nan")
    reason: str = ""
    noise: float | None = None

    @property
    def error(self) -> float | None:
        """Measured minus true value on the moved axis, m or deg."""
        return None if self.measured is None else float(self.measured[self.case.axis] - self.case.true_value)

    @property
    def error_percent(self) -> float | None:
        e = self.error
        return None if e is None else 100.0 * abs(e) / abs(self.case.true_value)

    def crosstalk(self) -> tuple[float, float] | tuple[None, None]:
        """Largest spurious translation (m) and rotation (deg) on the five other axes."""
        if self.measured is None:
            return None, None
        spurious = np.abs(self.measured.copy())
        spurious[self.case.axis] = 0.0
        return float(spurious[:3].max()), float(spurious[3:].max())


def case_results(cases, results: list[ImageResult], frames_in_view=None) -> list[CaseResult]:
    """Each case's outcome from the image results: ``results[0]`` is the reference image, then one per case."""
    cases = list(cases)
    if len(results) != len(cases) + 1:
        raise ValueError(f"need the reference and one result per case: {len(cases) + 1}, got {len(results)}")
    view = np.ones(len(cases) + 1, bool) if frames_in_view is None else np.asarray(frames_in_view, bool)
    ref = results[0]
    out = []
    for case, res, seen in zip(cases, results[1:], view[1:]):
        if ref.status != "ok":
            out.append(CaseResult(case, "no_reference", None, bool(seen), reason=f"reference image: {ref.reason}"))
        elif res.status != "ok":
            out.append(CaseResult(case, res.status, None, bool(seen), res.n_points, res.rms_px, res.reason))
        else:
            m = motions_from_poses(res.T_cam_from_vessel[None], ref.T_cam_from_vessel)[0]
            noise = (None if res.sem is None or ref.sem is None
                     else float(np.hypot(res.sem[case.axis], ref.sem[case.axis])))
            out.append(CaseResult(case, "seeded" if res.seeded else "ok", m, bool(seen), res.n_points, res.rms_px,
                                  noise=noise))
    return out


@dataclass(frozen=True)
class SolverReport:
    """One solver's run over the static tests."""

    label: str
    reference: ImageResult
    cases: tuple[CaseResult, ...] = field(default_factory=tuple)
    #: The reference image's own pose error against the renderer's truth (6,), m and deg.
    reference_error: np.ndarray | None = None


def _reference_error(ref: ImageResult, scene: Scene) -> np.ndarray | None:
    """Measured T_earth_from_vessel of the reference image as motions (its truth is all zero)."""
    if ref.T_cam_from_vessel is None:
        return None
    T_ev = invert_transform(scene.T_cam_from_earth) @ ref.T_cam_from_vessel
    return motions_from_poses(T_ev[None], np.eye(4))[0]


#: The background plate's frames take their sensor noise from frame indices from here on,
#: apart from every pose's frames.
PLATE_FRAME_INDEX = 1_000_000


def _rendered_once(setup: VerificationSetup, folder: Path, stamp_name: str, extra: dict, n_images: int,
                   render) -> None:
    """Run ``render`` (which writes ``image_%04d.png`` into ``folder``), then encode them as a
    clip for "h264", unless the stamp says that this set-up (and ``extra``) is there already."""
    stamp = folder / stamp_name
    params = {**asdict(setup), **extra}
    params.pop("seed_refused")  # how the images are measured, not what they show
    if stamp.exists() and json.loads(stamp.read_text()) == json.loads(json.dumps(params)):
        return
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("image_*.png"):  # a longer earlier run would leave extra images
        old.unlink()
    render()
    if setup.codec == "h264":
        with H264Writer(folder / "video.mp4", setup.resolution_wh, Fraction(1), setup.crf) as video:
            for k in range(n_images):
                video.write(cv2.cvtColor(cv2.imread(str(folder / f"image_{k:04d}.png")), cv2.COLOR_BGR2RGB))
    stamp.write_text(json.dumps(params))


def _render_plate(setup: VerificationSetup, scene: Scene, folder: Path) -> np.ndarray:
    """Render (or re-use) the background plate, the scene without the cube: as many frames
    as a pose has, each with its own sensor noise (encoded as a clip for "h264"), averaged
    by :func:`~vesselmotion.ingest.background.read_background` as ``process --background``
    reads one."""
    from ..ingest.background import read_background

    plate_dir = folder / "plate"
    n = int(setup.frames_per_pose)

    def render() -> None:
        renderer = FrameRenderer(replace(scene, bodies=()), RenderOptions(seed=setup.seed, supersample=setup.supersample))
        for k in range(n):
            rgb = renderer.finish(renderer.render(np.eye(4), 0.0), PLATE_FRAME_INDEX + k)
            cv2.imwrite(str(plate_dir / f"image_{k:04d}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))

    _rendered_once(setup, plate_dir, "plate-params.json", {}, n, render)
    spec = plate_dir / "video.mp4" if setup.codec == "h264" else plate_dir / "image_*.png"
    return read_background(spec, setup.resolution_wh, max_frames=n)


def _render(setup: VerificationSetup, scene: Scene, poses: np.ndarray, folder: Path) -> Iterator[np.ndarray | None]:
    """Render (or re-use) the images and yield them greyscale, decoded from the clip for "h264"
    (one at a time: a run of many frames per pose need not hold them all)."""
    _rendered_once(setup, folder, "bench-params.json", {"poses": poses.tolist()}, poses.shape[0],
                   lambda: render_static(scene, poses, folder, RenderOptions(seed=setup.seed, supersample=setup.supersample)))
    from ..ingest.sources import open_source

    spec, fps = (folder / "video.mp4", None) if setup.codec == "h264" else (folder / "image_*.png", 1.0)
    with open_source(spec, fps) as src:
        for frame in src:
            yield frame.image


def run_verification(setup: VerificationSetup, folder, solvers: dict[str, SolverConfig | TrackerConfig],
                     cases=None, with_plate=()) -> list[SolverReport]:
    """Render the reference and every case's pose, measure each image, and compare with the truth.

    Parameters
    ----------
    setup : VerificationSetup
    folder : str or Path
        Where the images are rendered (re-used when the set-up and poses match).
    solvers : dict of str -> SolverConfig or TrackerConfig
        Label -> solver (or whole tracking configuration); every image is measured with each.
    cases : sequence of StaticCase, optional
        Defaults to :func:`static_cases` (the study's 24 tests).
    with_plate : collection of str
        Labels of ``solvers`` measured with a background plate (the scene without the cube,
        :func:`_render_plate`), as ``process --background`` measures.
    """
    cases = static_cases() if cases is None else tuple(cases)
    scene = verification_scene(setup)
    poses = np.vstack([np.zeros((1, 6))] + [c.pose[None] for c in cases])
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n = int(setup.frames_per_pose)
    unknown = sorted(set(with_plate) - set(solvers))
    if unknown:
        raise ValueError(f"with_plate names {unknown}, which are not among the solvers {sorted(solvers)}")
    plate = _render_plate(setup, scene, folder) if with_plate else None
    backgrounds = {label: plate for label in with_plate}
    detect = DetectConfig(labelling=LabellingConfig(viewing_side=setup.viewing_side, max_tilt_deg=_MAX_TILT_DEG))
    seeds = _operator_seeds(scene, np.repeat(poses, n, axis=0), setup.seed) if setup.seed_refused else None
    per_image, frames = [], []
    for k, img in enumerate(_render(setup, scene, np.repeat(poses, n, axis=0), folder)):
        frames.append(measure_image(img, scene.camera, scene.vessel, solvers, detect,
                                    None if seeds is None else seeds[k], backgrounds))
        if len(frames) == n:  # one pose's frames: their mean pose
            per_image.append({label: mean_result([m[label] for m in frames]) for label in solvers})
            frames = []
    if len(per_image) != poses.shape[0] or frames:
        raise RuntimeError(f"{folder}: rendered {poses.shape[0] * n} frames but read back "
                           f"{len(per_image) * n + len(frames)} images")
    view = in_frame(scene, poses)
    reports = []
    for label in solvers:
        results = [r[label] for r in per_image]
        reports.append(SolverReport(label, results[0], tuple(case_results(cases, results, view)),
                                    _reference_error(results[0], scene)))
    return reports


def _operator_seeds(scene: Scene, poses: np.ndarray, seed: int) -> list[dict]:
    """Per image, an operator's clicks on the visible corners: the renderer's positions, each
    off by up to 2 px (as ``vesselmotion synth`` writes seed.json)."""
    rng = np.random.default_rng(seed + 7919)
    T_ev = T_earth_from_vessel(poses)
    return [seed_from_truth(truth_points(scene, T), 0, rng).targets for T in T_ev]


def _fmt(v: float | None, rotation: bool) -> str:
    """A signed value (m or deg) in mm or deg."""
    if v is None:
        return "-"
    return f"{v:+.3f} deg" if rotation else f"{v * 1000:+.3f} mm"


def _row(r: CaseResult) -> str:
    c, rot = r.case, r.case.is_rotation
    true = f"{c.true_value:+.0f} deg" if rot else f"{c.true_value * 1000:+.0f} mm"
    study = "–" if c.study_percent is None else f"{c.study_percent:.2f}"
    status = r.status if r.in_frame else f"{r.status} (cube leaves the frame)"
    if r.measured is None:
        return (f"{c.dof:<6}{true:>10}  {'FAILED':>13}  {'-':>13}{'-':>8}{'-':>9}{study:>8}  {'-':>21}{'-':>5}{'-':>8}"
                f"  {status}")
    xt_m, xt_deg = r.crosstalk()
    meas = _fmt(float(r.measured[c.axis]), rot)
    xt = f"{xt_m * 1000:.3f} mm {xt_deg:.3f} deg"
    noise = "-" if r.noise is None else f"±{r.noise if rot else r.noise * 1000:.3f}"
    return (f"{c.dof:<6}{true:>10}  {meas:>13}  {_fmt(r.error, rot):>13}{noise:>8}{r.error_percent:>9.3f}{study:>8}  "
            f"{xt:>21}{r.n_points:>5}{r.rms_px:>8.3f}  {status}")


def _targets(report: SolverReport) -> list[str]:
    """Issue 4's static-test targets against this run; failed rows count as not met."""
    at10 = [r for r in report.cases if not r.case.is_rotation and np.isclose(abs(r.case.true_value), 0.010)]
    big = [r for r in report.cases if not r.case.is_rotation and abs(r.case.true_value) >= 0.150 - 1e-12]
    rot = [r for r in report.cases if r.case.is_rotation]
    lines = []
    # in_unit(v, r): a magnitude v (m or deg) of row r in the target's unit; used for the
    # error and for its noise alike.
    for name, rows, in_unit, limit, unit in (
        ("|error| at 10 mm", at10, lambda v, r: v * 1000, TARGET_MM_AT_10MM, "mm"),
        ("error from 150 mm up", big, lambda v, r: 100.0 * v / abs(r.case.true_value), TARGET_PERCENT_FROM_150MM, "%"),
        ("|error| of rotations", rot, lambda v, r: v, TARGET_DEG, "deg"),
    ):
        if not rows:
            continue
        measured = [r for r in rows if r.measured is not None]
        ok = [in_unit(abs(r.error), r) for r in measured]
        failed = len(rows) - len(ok)
        verdict = "met" if ok and not failed and max(ok) <= limit else "NOT met"
        got = f"worst {max(ok):.3f} {unit}" if ok else "no measurement"
        noise = [in_unit(r.noise, r) for r in measured if r.noise is not None]
        spread = f" (sensor noise of the means, 1 sigma: up to {max(noise):.3f} {unit})" if noise else ""
        lines.append(f"  target {name} <= {limit:g} {unit}: {got} over {len(ok)} rows"
                     f"{f', {failed} failed' if failed else ''} -> {verdict}{spread}")
    return lines


def format_report(reports: list[SolverReport], setup: VerificationSetup) -> str:
    """The tables (one per solver): measured value, error, % error beside the study's, cross-talk."""
    head = (f"{'dof':<6}{'true':>10}  {'measured':>13}  {'error':>13}{'noise':>8}{'error %':>9}{'study %':>8}  "
            f"{'cross-talk (others)':>21}{'pts':>5}{'rms px':>8}  status")
    lines = [f"bench verification (the study's static tests): {setup.describe()}",
             f"each image measured on its own: unaided detection (viewing side {setup.viewing_side!r}) -> "
             "edge-fitted corners -> pose" + ("" if setup.frames_per_pose == 1 else " (then each pose's frames averaged)")
             + "; motions relative to the reference image"
             + ("; an image the detector refuses is measured from an operator's seed (renderer's corners, "
                "<= 2 px off): its row says 'seeded'" if setup.seed_refused else "")]
    for rep in reports:
        ref = rep.reference
        ref_text = (f"ok, {ref.n_points} points, rms {ref.rms_px:.3f} px" if ref.status == "ok"
                    else f"{ref.status}: {ref.reason}")
        lines += ["", f"solver {rep.label}; reference image: {ref_text}"]
        if rep.reference_error is not None:
            e = rep.reference_error
            lines.append(f"  reference image's own error vs truth (cancels in part): {e[0] * 1000:+.2f} "
                         f"{e[1] * 1000:+.2f} {e[2] * 1000:+.2f} mm, {e[3]:+.3f} {e[4]:+.3f} {e[5]:+.3f} deg")
        lines += [head, "-" * len(head)]
        lines += [_row(r) for r in rep.cases]
        reasons = sorted({f"{r.case.dof} {r.case.true_value:+g}: {r.reason}" for r in rep.cases if r.measured is None})
        lines += [f"  failed: {text[:160]}" for text in reasons]
        lines += _targets(rep)
    return "\n".join(lines)
