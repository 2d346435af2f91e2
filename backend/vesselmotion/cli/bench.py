"""``vesselmotion bench ...``: benchmarks that print figures (speed and accuracy targets live
here, not in timed tests)."""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import click

from ..bench.accuracy import ClipFiles, decode_rate, format_table, run_solver
from ..motion.smoothing import SmootherConfig
from ..synth.scene import TargetShift
from ..vision.pose import DEFAULT_SOLVER, SolverConfig
from ..vision.tracker import TrackerConfig
from . import main


@main.group()
def bench() -> None:
    """Benchmarks that print tables of measured figures."""


def _render_clip(folder: Path, duration_s: float, resolution: tuple[int, int], seed: int, crf: int,
                 quiet: bool, scene: str = "vessel", contrast: float = 1.0, shift=None) -> ClipFiles:
    from ..formats.vessel import vessel_to_dict
    from ..synth.presets import default_scene, marker_scene
    from ..synth.render import RenderOptions
    from ..synth.writer import render_clip

    clip = ClipFiles(folder)
    stamp = folder / "bench-params.json"
    the_scene = (marker_scene if scene == "markers" else default_scene)(resolution)
    # The vessel is part of the key: a clip rendered before its targets changed is redone.
    vessel_doc = json.dumps(vessel_to_dict(the_scene.vessel), sort_keys=True).encode()
    params = {"duration_s": duration_s, "resolution": list(resolution), "seed": seed, "crf": crf,
              "vessel_sha1": hashlib.sha1(vessel_doc).hexdigest()[:12]}
    if scene != "vessel":
        params["scene"] = scene
    if contrast != 1.0:
        params["contrast"] = contrast
    if shift is not None:
        params["shift"] = [shift.target, shift.at_s, list(shift.offset_m)]
    if clip.complete() and stamp.exists() and json.loads(stamp.read_text()) == params:
        return clip

    def progress(done: int, total: int) -> None:
        if not quiet and sys.stderr.isatty():
            sys.stderr.write(f"\rrendering {done}/{total}   ")

    render_clip(the_scene, folder, duration_s=duration_s, fps=25.0,
                options=RenderOptions(seed=seed, crf=crf, contrast=contrast), progress=progress, shift=shift)
    if not quiet and sys.stderr.isatty():
        sys.stderr.write("\n")
    stamp.write_text(json.dumps(params))
    return clip


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as err:
        raise click.BadParameter(f"{text!r}: expected WIDTHxHEIGHT, e.g. 1920x1080") from err
    return w, h


@bench.command()
@click.option("--duration", "duration_s", type=float, default=20.0, show_default=True, help="Clip length, s (25 fps).")
@click.option("--resolution", default="1920x1080", show_default=True, help="WIDTHxHEIGHT.")
@click.option("--seed", type=int, default=1, show_default=True, help="Seeds the motions, noise and seed clicks.")
@click.option("--crf", type=click.IntRange(0, 51), default=20, show_default=True,
              help="H.264 quality; 20 gives ~4.4 Mbit/s at 1080p25, a typical camera stream (18: ~16 Mbit/s).")
@click.option("--workdir", type=click.Path(file_okay=False), default="data/bench/accuracy", show_default=True,
              help="Where the clip is rendered (re-used when its parameters match).")
@click.option("--solvers", default=f"{DEFAULT_SOLVER},posit", show_default=True,
              help="Comma-separated solvers to compare (the first is the default's row).")
@click.option("--lab-crf", type=click.IntRange(0, 51), default=16, show_default=True,
              help="H.264 quality of the laboratory-recording rows (16: ~34 Mbit/s at 1080p25).")
@click.option("--quick", is_flag=True, help="Only the solver rows (no unseeded / cubes-only / superstructure-only rows).")
@click.option("--quiet", is_flag=True)
def accuracy(duration_s, resolution, seed, crf, lab_crf, workdir, solvers, quick, quiet):
    """RMSE against ground truth per DOF and the process rate, on the study-like clip."""
    wh = _resolution(resolution)
    clip_name = f"{wh[0]}x{wh[1]}-{duration_s:g}s-seed{seed}-crf{crf}"
    clip = _render_clip(Path(workdir) / f"clip-{clip_name}", duration_s, wh, seed, crf, quiet)
    mbit = clip.video.stat().st_size * 8 / duration_s / 1e6
    runs = []
    for name in [s.strip() for s in solvers.split(",") if s.strip()]:
        cfg = SolverConfig(method=name, refine=name != "posit")
        label = name + ("+lm+weighted, all targets" if name != "posit" else " (the study's), all")
        runs.append(run_solver(clip, label, cfg))
    # The targets on deck alone, without the hull's declared edges (as before they existed).
    on_deck = ("cube_fwd", "cube_aft", "bridge")
    runs.append(run_solver(clip, "default, on-deck targets only (no hull)", SolverConfig(), targets=on_deck))
    if not quick:
        default = SolverConfig()
        runs.append(run_solver(clip, "default, unseeded (detector)", default, viewing_side="starboard"))
        runs.append(run_solver(clip, "default, the two cubes only", default, targets=("cube_fwd", "cube_aft")))
        runs.append(run_solver(clip, "default, superstructure only", default, targets=("bridge",)))
        runs.append(run_solver(clip, "on-deck targets + model-based edge refinement", default, targets=on_deck,
                               model_refine=True))
        runs.append(run_solver(clip, "default + RTS smoother (6.5 Hz)", default, smoother=SmootherConfig()))
        # The static tests' settings (process --still) on video: why they are not the default.
        runs.append(run_solver(clip, "still-image settings (--still), on video", default, still=True))
        hazy = _render_clip(Path(workdir) / f"hazy-{clip_name}", duration_s, wh, seed, crf, quiet, contrast=0.5)
        runs.append(run_solver(hazy, "low-contrast clip (contrast 0.5)", default))
        small = (wh[0] * 2 // 3, wh[1] * 2 // 3)
        if small[0] >= 640:
            lowres = _render_clip(Path(workdir) / f"clip-{small[0]}x{small[1]}-{duration_s:g}s-seed{seed}-crf{crf}",
                                  duration_s, small, seed, crf, quiet)
            runs.append(run_solver(lowres, f"{small[0]}x{small[1]} clip", default))
        markers = _render_clip(Path(workdir) / f"markers-{clip_name}", duration_s, wh, seed, crf, quiet, scene="markers")
        runs.append(run_solver(markers, "markers clip: 3 ArUco, unaided", default, unaided=True))
        runs.append(run_solver(markers, "markers clip: 3 ArUco, seeded", default))
        # Compression, not noise or glints, limits the precision (see the README): the
        # same scene recorded at a laboratory's quality.
        lab = _render_clip(Path(workdir) / f"clip-{wh[0]}x{wh[1]}-{duration_s:g}s-seed{seed}-crf{lab_crf}",
                           duration_s, wh, seed, lab_crf, quiet)
        lab_mbit = lab.video.stat().st_size * 8 / duration_s / 1e6
        runs.append(run_solver(lab, f"lab recording crf {lab_crf} ({lab_mbit:.0f} Mbit/s)", default))
        runs.append(run_solver(lab, f"lab recording crf {lab_crf}, on-deck targets only", default, targets=on_deck))
        runs.append(run_solver(lab, f"lab recording crf {lab_crf}, unseeded", default, viewing_side="starboard"))
        # A target knocked out of place half-way (vessel.json still declares it where it was):
        # with target health the motions survive it; without, the joint solve absorbs it.
        for target, offset_mm in (("cube_aft", (2.0, 0.0, 0.0)), ("cube_fwd", (0.0, 0.0, 5.0))):
            shift = TargetShift(target, duration_s / 2, tuple(v / 1000 for v in offset_mm))
            what = f"{target} moved {'/'.join(f'{v:g}' for v in offset_mm)} mm at {duration_s / 2:g} s"
            bumped = _render_clip(Path(workdir) / f"shift-{target}-{clip_name}", duration_s, wh, seed, crf, quiet,
                                  shift=shift)
            runs.append(run_solver(bumped, f"{what}, target health", default))
            runs.append(run_solver(bumped, f"{what}, no health", default, health=False))
    title = (f"bench accuracy: {wh[0]}x{wh[1]} H.264 crf {crf} ({mbit:.1f} Mbit/s), {duration_s:g} s at 25 fps, "
             f"seed {seed}; two 80 mm cubes + meshed bridge + the hull's edges, seeded; RMSE vs truth at model scale")
    click.echo(format_table(runs, decode_rate(clip.video), title))


@bench.command()
@click.option("--resolution", default="1920x1080", show_default=True, help="WIDTHxHEIGHT.")
@click.option("--seed", type=int, default=1, show_default=True, help="Seeds the rendering noise.")
@click.option("--codec", type=click.Choice(["png", "h264"]), default="png", show_default=True,
              help="png: lossless stills; h264: the same stills as a clip, one frame per pose, decoded.")
@click.option("--crf", type=click.IntRange(0, 51), default=18, show_default=True, help="H.264 quality (--codec h264).")
@click.option("--workdir", type=click.Path(file_okay=False), default="data/bench/verification", show_default=True,
              help="Where the images are rendered (re-used when the set-up matches).")
@click.option("--solvers",
              default=f"{DEFAULT_SOLVER},{DEFAULT_SOLVER}+edges,{DEFAULT_SOLVER}+still,{DEFAULT_SOLVER}+plate,posit",
              show_default=True,
              help="Comma-separated solvers to compare (posit without refinement: the study's; a '+edges' "
                   "suffix adds the model-based refinement on the edge lines, as process --model-refine; "
                   "'+still' measures with the still-image settings, as process --still; '+plate' with them "
                   "and a background plate, the floor rendered without the cube, as process --background).")
@click.option("--frames-per-pose", type=click.IntRange(min=1), default=1, show_default=True,
              help="Frames of each still pose, measured as their mean pose (1: one photograph, as the study).")
@click.option("--seed-refused/--no-seed-refused", default=True, show_default=True,
              help="Measure an image the detector refuses (an ambiguous labelling) from an operator's seed "
                   "(the renderer's corners, <= 2 px off) instead of leaving a failed row; such rows say 'seeded'.")
@click.option("--supersample", type=click.IntRange(1, 8), default=2, show_default=True,
              help="Render the cube at NxN sub-pixels, blurred before they are integrated into pixels as by "
                   "a camera's optics; 1: blur the integrated pixels (the renderer of the benchmark clips).")
@click.option("--floor-texture", type=click.FloatRange(0.0, 1.0, max_open=True), default=None,
              help="Relative brightness modulation of the floor's texture beside the cube (0: a plain floor). "
                   "[default: the lone-cube scene's]")
def verification(resolution, seed, codec, crf, workdir, solvers, frames_per_pose, seed_refused, supersample,
                 floor_texture):
    """The study's static tests (Tables 1-6): one cube displaced and rotated, each pose measured on its own."""
    from ..bench.verification import VerificationSetup, format_report, run_verification

    wh = _resolution(resolution)
    setup = VerificationSetup(resolution_wh=wh, seed=seed, codec=codec, crf=crf, frames_per_pose=frames_per_pose,
                              seed_refused=seed_refused, supersample=supersample,
                              **({} if floor_texture is None else {"floor_texture": floor_texture}))
    configs, plated = {}, []
    for spec in [s.strip() for s in solvers.split(",") if s.strip()]:
        name, _, extra = spec.partition("+")
        if extra not in ("", "edges", "still", "plate"):
            raise click.BadParameter(f"{spec!r}: a solver name, optionally with '+edges', '+still' or '+plate'",
                                     param_hint="--solvers")
        label = name + ("+lm+weighted" if name != "posit" else " (the study's)")
        solver = SolverConfig(method=name, refine=name != "posit")
        if extra == "still":
            configs[label + " + edge refinement, still-image settings"] = TrackerConfig(solver=solver, still=True)
        elif extra == "plate":
            plated.append(label + " + edge refinement, still-image settings, background plate")
            configs[plated[-1]] = TrackerConfig(solver=solver, still=True)
        elif extra:
            configs[label + " + edge refinement"] = TrackerConfig(solver=solver, model_refine=True)
        else:
            configs[label] = solver
    folder = Path(workdir) / (f"{wh[0]}x{wh[1]}-seed{seed}-{codec}" + (f"-crf{crf}" if codec == "h264" else "")
                              + (f"-x{frames_per_pose}" if frames_per_pose > 1 else "")
                              + (f"-ss{supersample}" if supersample > 1 else "")
                              + (f"-floor{setup.floor_texture:g}"
                                 if setup.floor_texture != VerificationSetup.floor_texture else ""))
    click.echo(format_report(run_verification(setup, folder, configs, with_plate=plated), setup))
