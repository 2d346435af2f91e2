"""``vesselmotion process``: a recording in, the vessel's six motions out."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click
import numpy as np

from ..errors import VesselMotionError
from ..formats.camera import read_camera
from ..formats.motions import write_motions
from ..formats.seed import read_seed
from ..formats.vessel import read_vessel
from ..ingest.background import read_background
from ..ingest.pipeline import measure_source, series_from_records
from ..ingest.sources import open_source
from ..motion.froude import to_prototype
from ..motion.poses import Reference
from ..motion.smoothing import SmootherConfig, smooth_series
from ..vision.detect_cuboid import DetectConfig
from ..vision.labelling import LabellingConfig
from ..vision.pose import DEFAULT_SOLVER, SOLVERS, SolverConfig
from ..vision.tracker import TrackerConfig
from . import main


def parse_reference(text: str) -> Reference:
    """``first`` | ``time:T`` | ``mean:T:W`` (seconds)."""
    parts = text.split(":")
    try:
        if parts == ["first"]:
            return Reference("first")
        if parts[0] == "time" and len(parts) == 2:
            return Reference("time", float(parts[1]))
        if parts[0] == "mean" and len(parts) == 3:
            return Reference("mean", float(parts[1]), float(parts[2]))
    except ValueError as err:
        raise click.BadParameter(str(err)) from err
    raise click.BadParameter(f"{text!r}: expected first, time:T or mean:T:W (seconds)")


class _Progress:
    """One status line on a terminal (frames, frames/s, ETA); silent when not a terminal."""

    def __init__(self, total: int | None, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.t0 = time.perf_counter()
        self.last = 0.0

    def update(self, done: int, lost: int) -> None:
        now = time.perf_counter()
        if not self.enabled or now - self.last < 0.25:
            return
        self.last = now
        rate = done / max(now - self.t0, 1e-9)
        eta = ""
        if self.total:
            remaining = max(self.total - done, 0) / max(rate, 1e-9)
            eta = f" · ETA {int(remaining // 60)}:{int(remaining % 60):02d}"
        of = f"/{self.total}" if self.total else ""
        sys.stderr.write(f"\rframes {done}{of} · {rate:6.1f} fps · lost {lost}{eta}   ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


@main.command()
@click.argument("input_spec", metavar="INPUT")
@click.option("--camera", "camera_path", required=True, type=click.Path(dir_okay=False), help="camera.json or OpenCV YAML/XML.")
@click.option("--vessel", "vessel_path", required=True, type=click.Path(dir_okay=False), help="vessel.json.")
@click.option("--seed", "seed_path", type=click.Path(dir_okay=False),
              help="seed.json (where each target is in one frame); without it the cuboid targets are found unaided.")
@click.option("--viewing-side", default="", help="Where the camera stands, e.g. 'starboard bow': resolves a "
              "symmetric set of cubes when no seed is given.")
@click.option("--out", "out_path", required=True, type=click.Path(dir_okay=False), help="Motions file to write.")
@click.option("--format", "fmt", type=click.Choice(["csv", "json"]), default="csv", show_default=True)
@click.option("--solver", type=click.Choice(list(SOLVERS)), default=DEFAULT_SOLVER, show_default=True,
              help="Pose solver; 'posit' reproduces the source study (no refinement).")
@click.option("--no-refine", is_flag=True, help="Skip the Levenberg-Marquardt polish of each pose.")
@click.option("--model-refine", is_flag=True,
              help="Refine each pose on the measured edge lines (model-based; see `bench accuracy`).")
@click.option("--still", is_flag=True,
              help="Still-image settings, for photographs or a model held still (static tests): the edge "
                   "refinement, edges sampled further from their corners, low-contrast edges counting less. "
                   "Worse on video.")
@click.option("--background", "background_spec", type=str,
              help="A background plate: the scene without the targets (one image, or a video, folder or glob "
                   "whose frames are averaged), filmed from the same camera position. The silhouettes' edges "
                   "are corrected for the background's texture; implies --still (without its contrast "
                   "weighting, which the plate makes unnecessary). For a still floor or basin (static tests), "
                   "not for moving water.")
@click.option("--prototype", is_flag=True, help="Write prototype values (Froude, the vessel's scale).")
@click.option("--reference", "reference", default="first", show_default=True,
              help="Zero of the motions: first | time:T | mean:T:W (seconds).")
@click.option("--fps", type=float, help="Frame rate of an image folder or glob.")
@click.option("--start", "start_s", type=float, help="Start time, seconds.")
@click.option("--end", "end_s", type=float, help="End time, seconds.")
@click.option("--step", type=click.IntRange(min=1), default=1, show_default=True, help="Use every Nth frame.")
@click.option("--smooth", "smooth_hz", type=float, default=None,
              help="Also write an RTS-smoothed copy (OUT.smoothed.csv/json) with gain 0.5 at this frequency, Hz at "
                   "the data's scale (>= 3.2 x the highest wave frequency keeps it within 1 %); the raw file is unchanged.")
@click.option("--quiet", is_flag=True, help="No progress line.")
def process(input_spec, camera_path, vessel_path, seed_path, viewing_side, out_path, fmt, solver, no_refine,
            model_refine, still, background_spec, prototype, reference, fps, start_s, end_s, step, smooth_hz, quiet):
    """Measure the six motions of the vessel in INPUT (a video file, image folder or glob)."""
    ref = parse_reference(reference)
    camera = read_camera(camera_path)
    vessel = read_vessel(vessel_path)
    seed = read_seed(seed_path, vessel) if seed_path else None
    try:
        detect = DetectConfig(labelling=LabellingConfig(viewing_side=viewing_side))
    except ValueError as err:
        raise click.BadParameter(str(err), param_hint="--viewing-side") from err
    is_posit = solver == "posit"
    config = TrackerConfig(solver=SolverConfig(method=solver, refine=not (no_refine or is_posit)),
                           model_refine=model_refine, still=still or background_spec is not None)
    background = None
    if background_spec is not None:
        try:
            background = read_background(background_spec, camera.image_size_wh)
        except VesselMotionError as err:
            raise click.BadParameter(str(err), param_hint="--background") from err
    t0 = time.perf_counter()
    lost = 0
    with open_source(input_spec, fps=fps, start_s=start_s, end_s=end_s, step=step) as src:
        total = src.info.n_frames_estimate
        if total and step > 1:
            total = total // step
        bar = _Progress(total, enabled=not quiet and sys.stderr.isatty())

        def on_record(rec, n_done):
            nonlocal lost
            lost += rec.status != "ok"
            bar.update(n_done, lost)

        try:
            records = measure_source(src, camera, vessel, seed, config, on_record, detect, background)
        finally:
            bar.close()
    wall = time.perf_counter() - t0
    meta = {"source": str(input_spec), "solver": solver, "scale": "model" if vessel.scale != 1 else "full size",
            "vessel": vessel.name}
    events = [f"frame {r.index} (t = {r.t_s:.2f} s): {r.health_event.describe()}"
              for r in records if r.health_event is not None]
    if events:
        meta["target_health"] = events
    series = series_from_records(records, ref, meta)
    if prototype:
        series = to_prototype(series, vessel.scale)
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    write_motions(out_path, series, fmt=fmt)
    if smooth_hz is not None:
        try:
            cfg = SmootherConfig(cutoff_hz=smooth_hz)
        except ValueError as err:
            raise click.BadParameter(str(err), param_hint="--smooth") from err
        p = Path(out_path)
        write_motions(p.with_name(f"{p.stem}.smoothed{p.suffix}"), smooth_series(series, cfg), fmt=fmt)
    _summary(series, wall)
    for event in events:
        click.echo(f"warning: target health, {event}", err=True)


def _summary(series, wall_s: float) -> None:
    ok = series.ok
    n = len(series)
    med = float(np.nanmedian(series.rms_px[ok])) if ok.any() else float("nan")
    counts: dict[str, int] = {}
    for s in series.status:
        if s != "ok":
            counts[s] = counts.get(s, 0) + 1
    why = ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "none"
    click.echo(
        f"{n} frames in {wall_s:.1f} s ({n / max(wall_s, 1e-9):.1f} frames/s): "
        f"{int(ok.sum())} measured, {n - int(ok.sum())} without a measurement ({why}); "
        f"median rms {med:.3f} px"
    )


__all__ = ["process", "parse_reference", "VesselMotionError"]
