"""``vesselmotion synth``: render a synthetic clip (or still images) with its ground truth."""

from __future__ import annotations

import sys

import click

from ..synth.motions import read_poses_csv
from ..synth.presets import default_scene, marker_scene, single_cube_scene
from ..synth.render import RenderOptions
from ..synth.scene import TargetShift
from ..synth.writer import ClipSummary, render_clip, render_static
from . import main


class _OneLineErrors(click.Command):
    """Report a bad option as one line (``error: ...``) instead of click's usage block."""

    def parse_args(self, ctx, args):
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as err:
            raise click.ClickException(err.format_message()) from None


#: The scenes ``--scene`` offers (presets of vesselmotion.synth.presets).
_SCENES = {"vessel": default_scene, "markers": marker_scene, "cube": single_cube_scene}


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise click.ClickException(f"--resolution must be WIDTHxHEIGHT, e.g. 1280x720; got {text!r}") from None
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise click.ClickException(f"--resolution needs even sizes of at least 16 px, got {w}x{h}")
    return w, h


def _shift(text: str | None) -> TargetShift | None:
    """``TARGET:T_S:DX,DY,DZ`` (seconds; millimetres in vessel axes) -> TargetShift."""
    if text is None:
        return None
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        offset = tuple(float(v) / 1000 for v in parts[2].split(","))
        if len(offset) != 3:
            raise ValueError
        return TargetShift(parts[0], float(parts[1]), offset)
    except ValueError:
        raise click.ClickException(
            f"--shift must be TARGET:SECONDS:DX,DY,DZ (mm, vessel axes), e.g. cube_aft:10:2,0,0; got {text!r}"
        ) from None


def _progress(done: int, total: int) -> None:
    if done == total or done % max(1, total // 50) == 0:
        click.echo(f"\rrendering {done}/{total}", nl=done == total, err=True)


def _summary(s: ClipSummary, what: str) -> None:
    w, h = s.size_wh
    rate = f" at {s.fps:g} fps" if s.fps is not None else ""
    click.echo(f"wrote {s.n_frames} {what} {w}x{h}{rate} to {s.out_dir} in {s.elapsed_s:.1f} s "
               f"({s.render_fps:.1f} frames/s)")
    files = s.files if len(s.files) <= 8 else s.files[:2] + ("...",) + s.files[-4:]
    click.echo("files: " + ", ".join(files))


@main.command("synth", cls=_OneLineErrors)
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--duration", type=float, default=10.0, show_default=True, help="Clip length, s.")
@click.option("--fps", type=float, default=25.0, show_default=True, help="Frame rate (e.g. 25 or 29.97).")
@click.option("--resolution", default="1920x1080", show_default=True, help="WIDTHxHEIGHT; the camera scales.")
@click.option("--seed", type=int, default=1, show_default=True, help="Seed of every random draw.")
@click.option("--no-glints", is_flag=True, help="No moving glints on the water.")
@click.option("--contrast", type=float, default=1.0, show_default=True, help="Contrast (1 = as lit, <1 hazy).")
@click.option("--noise", type=float, default=1.5, show_default=True, help="Read noise sigma, DN.")
@click.option("--blur", type=float, default=0.7, show_default=True, help="Optical blur sigma, px.")
@click.option("--crf", type=int, default=18, show_default=True, help="H.264 quality (0-51, lower is better).")
@click.option("--supersample", type=int, default=1, show_default=True,
              help="Render the bodies at NxN sub-pixels and blur them before the pixels integrate, as a "
                   "camera does (1-8; 1: blur the integrated pixels, as the benchmark clips).")
@click.option("--static", "poses_csv", type=click.Path(dir_okay=False),
              help="CSV of poses (surge,sway,heave [m], roll,pitch,yaw [deg]): one PNG each, no video.")
@click.option("--scene", "scene_name", type=click.Choice(sorted(_SCENES)), default="vessel",
              show_default=True, help="The model vessel with cubes and bridge, the model with three "
                                      "ArUco markers, or one 80 mm cube alone (static tests).")
@click.option("--shift", "shift_text", metavar="TARGET:S:DX,DY,DZ",
              help="Knock a target out of place at S seconds by DX,DY,DZ mm (vessel axes); vessel.json "
                   "keeps its declared position (target-health tests).")
def synth_command(out_dir: str, duration: float, fps: float, resolution: str, seed: int, no_glints: bool,
                  contrast: float, noise: float, blur: float, crf: int, supersample: int, poses_csv: str | None,
                  scene_name: str, shift_text: str | None) -> None:
    """Render a synthetic scene with exact ground truth into OUT_DIR."""
    try:
        options = RenderOptions(seed=seed, glints=not no_glints, contrast=contrast, noise_sigma_dn=noise,
                                blur_sigma_px=blur, crf=crf, supersample=supersample)
        scene = _SCENES[scene_name](_resolution(resolution))
        if poses_csv is not None and shift_text is not None:
            raise click.ClickException("--shift needs a clip: it cannot be combined with --static")
        if poses_csv is not None:
            summary = render_static(scene, read_poses_csv(poses_csv), out_dir, options, _progress)
            _summary(summary, "images")
            return
        summary = render_clip(scene, out_dir, duration, fps, options=options, progress=_progress,
                              shift=_shift(shift_text))
    except ValueError as err:
        if hasattr(err, "source"):
            raise  # a FormatError: the command group reports it
        raise click.ClickException(str(err)) from None
    except OSError as err:
        click.echo(f"error: {err}", err=True)
        sys.exit(2)
    _summary(summary, "frames")
