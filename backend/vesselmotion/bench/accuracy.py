"""``vesselmotion bench accuracy``: the engine against ground truth on a synthetic clip.

The clip reproduces the source study's laboratory set-up (two 80 mm cubes on a 2.6 m
1:100 model, one camera about 3 m away at an oblique angle, lens distortion, H.264) with
known motions. Every solver is run through the same seeded tracking, and the whole
``process`` path (decoding included) is timed beside a decode-only pass of the same file.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from ..analysis.accuracy import DofErrors, errors_against_truth
from ..formats.camera import read_camera
from ..formats.motions import read_motions
from ..formats.seed import read_seed
from ..formats.vessel import read_vessel
from ..ingest.pipeline import measure_source, series_from_records
from ..ingest.sources import open_source
from ..motion.series import DOFS
from ..motion.smoothing import SmootherConfig, smooth_series
from ..vision.detect_cuboid import DetectConfig
from ..vision.labelling import LabellingConfig
from ..vision.pose import SolverConfig
from ..vision.target_health import HealthConfig
from ..vision.tracker import TrackerConfig

__all__ = ["ClipFiles", "SolverRun", "run_solver", "decode_rate", "format_table", "STUDY_FIGURES"]

#: The source study's dynamic-test RMSE against its reference optical system (model scale):
#: 5.8-16.8 mm and 0.23-0.29 deg (its abstract); quoted beside our figures.
STUDY_FIGURES = "study: 5.8-16.8 mm, 0.23-0.29 deg"

#: Targets of the engine issue for the default solver (model scale).
TARGET_MM = 1.0
TARGET_DEG = 0.10


@dataclass(frozen=True)
class ClipFiles:
    """The files of a rendered clip (as written by ``vesselmotion synth``)."""

    folder: Path

    @property
    def video(self) -> Path:
        return self.folder / "video.mp4"

    @property
    def camera(self) -> Path:
        return self.folder / "camera.json"

    @property
    def vessel(self) -> Path:
        return self.folder / "vessel.json"

    @property
    def seed(self) -> Path:
        return self.folder / "seed.json"

    @property
    def truth(self) -> Path:
        return self.folder / "truth.csv"

    def complete(self) -> bool:
        return all(p.exists() for p in (self.video, self.camera, self.vessel, self.seed, self.truth))


@dataclass(frozen=True)
class SolverRun:
    """One solver's run over a clip: errors against truth and the process rate."""

    label: str
    errors: DofErrors
    frames_per_s: float
    health_events: tuple[str, ...] = ()


def run_solver(clip: ClipFiles, label: str, solver: SolverConfig, targets: tuple[str, ...] | None = None,
               viewing_side: str | None = None, unaided: bool = False,
               smoother: SmootherConfig | None = None, model_refine: bool = False,
               health: bool = True, still: bool = False) -> SolverRun:
    """Process the clip with ``solver`` (decoding included) and compare with the truth.

    ``targets`` restricts the vessel to the named targets (e.g. the superstructure only);
    ``viewing_side`` runs unseeded: the cubes are found by the detector in the first frame;
    ``unaided`` runs unseeded without a viewing side (markers name themselves);
    ``smoother`` compares the RTS-smoothed series instead of the raw one; ``model_refine``
    refines each pose on the edge lines (TrackerConfig.model_refine); ``health=False``
    turns the target-health monitor off (TrackerConfig.health); ``still`` measures with the
    still-image settings (TrackerConfig.still).
    """
    camera = read_camera(clip.camera)
    vessel = read_vessel(clip.vessel)
    if targets is not None:
        vessel = replace(vessel, targets=tuple(t for t in vessel.targets if t.name in targets))
    seed = read_seed(clip.seed)
    seed = type(seed)(seed.frame, {k: v for k, v in seed.targets.items() if k in {t.name for t in vessel.targets}})
    detect = None
    if viewing_side is not None:
        seed, detect = None, DetectConfig(labelling=LabellingConfig(viewing_side=viewing_side))
    elif unaided:
        seed = None
    config = TrackerConfig(solver=solver, model_refine=model_refine, health=HealthConfig(enabled=health),
                           still=still)
    t0 = time.perf_counter()
    with open_source(clip.video) as src:
        records = measure_source(src, camera, vessel, seed, config, detect=detect)
    wall = time.perf_counter() - t0
    series = series_from_records(records)
    if smoother is not None:
        series = smooth_series(series, smoother)
    truth = read_motions(clip.truth)
    events = tuple(f"frame {r.index} (t = {r.t_s:.2f} s): {r.health_event.describe()}"
                   for r in records if r.health_event is not None)
    return SolverRun(label, errors_against_truth(series, truth), len(records) / wall, events)


def decode_rate(video: Path) -> float:
    """Frames per second of decoding alone (greyscale), through the same frame source."""
    t0 = time.perf_counter()
    n = 0
    with open_source(video) as src:
        for _ in src:
            n += 1
    return n / (time.perf_counter() - t0)


def format_table(runs: list[SolverRun], decode_fps: float, title: str) -> str:
    """The benchmark table: RMSE per DOF (mm, deg), worst error, frames, rate."""
    width = max([30] + [len(r.label) + 1 for r in runs])
    head = (f"{'run':<{width}}" + "".join(f"{d + (' mm' if i < 3 else ' deg'):>11}" for i, d in enumerate(DOFS))
            + f"{'max mm':>9}{'max deg':>9}{'ok/frames':>11}{'bad':>5}{'fps':>8}")
    lines = [title, head, "-" * len(head)]
    for r in runs:
        e = r.errors
        worst_mm = max(e.max_abs[d] for d in DOFS[:3])
        worst_deg = max(e.max_abs[d] for d in DOFS[3:])
        lines.append(
            f"{r.label:<{width}}" + "".join(f"{e.rmse[d]:>11.3f}" for d in DOFS)
            + f"{worst_mm:>9.2f}{worst_deg:>9.3f}{f'{e.n_compared}/{e.n_frames}':>11}{e.n_bad:>5}{r.frames_per_s:>8.1f}"
        )
    for r in runs:
        for ev in r.health_events:
            lines.append(f"target health, {r.label}: {ev}")
    lines.append(f"decode only (same file, greyscale): {decode_fps:.1f} frames/s")
    lines.append(f"targets (first row): <= {TARGET_MM} mm, <= {TARGET_DEG} deg RMSE; >= 100 frames/s at 1080p; "
                 f"{STUDY_FIGURES}")
    lines.append("'bad' = frames reported ok with an error > 5 mm or > 0.5 deg")
    return "\n".join(lines)
