"""``vesselmotion calibrate``: calibrate a camera from views of a board, write camera.json."""

from __future__ import annotations

import glob
from pathlib import Path

import click
import cv2
import numpy as np

from ..errors import CalibrationError
from ..formats.camera import write_camera_json
from ..vision.calibration import (
    CALIB_FLAG_NAMES,
    DROP_FACTOR,
    CalibrationResult,
    calibrate,
    parse_board,
    parse_calibration_flags,
)
from . import main


def expand_image_paths(patterns) -> list[str]:
    """Files named or matched (glob) by ``patterns``, in order, each once.

    Raises
    ------
    CalibrationError
        A pattern that is neither an existing file nor matches any file, or no pattern.
    """
    paths: list[str] = []
    for pattern in patterns:
        if Path(pattern).is_file():
            matches = [pattern]
        else:
            matches = sorted(p for p in glob.glob(pattern) if Path(p).is_file())
        if not matches:
            raise CalibrationError(f"no image file matches {pattern!r}")
        paths.extend(p for p in matches if p not in paths)
    if not paths:
        raise CalibrationError("no images given; pass image files or a glob such as 'views/*.png'")
    return paths


def _report(result: CalibrationResult) -> None:
    cam = result.camera
    click.echo(
        f"{len(result.used_views)} views used, {len(result.skipped)} skipped; "
        f"overall RMS reprojection error {result.rms_px:.4f} px"
    )
    width = max(len(n) for n, _ in result.per_view)
    click.echo(f"{'view':<{width}}  RMS px")
    for name, rms in result.per_view:
        mark = "  <- drop suggested" if name in result.suggested_drops else ""
        click.echo(f"{name:<{width}}  {rms:6.4f}{mark}")
    for name, reason in result.skipped:
        click.echo(f"skipped {name}: {reason}")
    if result.suggested_drops:
        click.echo(
            f"views to drop (RMS > {DROP_FACTOR:g} x median): {', '.join(result.suggested_drops)}"
        )
    else:
        click.echo(f"no view has an RMS above {DROP_FACTOR:g} x the median")
    K = cam.camera_matrix
    click.echo(f"fx {K[0, 0]:.3f}  fy {K[1, 1]:.3f}  cx {K[0, 2]:.3f}  cy {K[1, 2]:.3f} px")
    click.echo("dist " + " ".join(f"{v:.6g}" for v in cam.dist_coeffs))


@main.command("calibrate")
@click.argument("images", nargs=-1, required=True)
@click.option("--board", "board_spec", required=True,
              help="chessboard:COLSxROWS:SQUARE_M (inner corners) or "
                   "charuco:SQUARESXxSQUARESY:SQUARE_M:MARKER_M:DICT")
@click.option("--out", "out_path", required=True, type=click.Path(dir_okay=False),
              help="camera.json to write")
@click.option("--flags", "flag_names", default="",
              help="comma-separated calibration flags: " + ", ".join(CALIB_FLAG_NAMES))
def calibrate_command(images, board_spec: str, out_path: str, flag_names: str) -> None:
    """Calibrate a camera from IMAGES (files or globs) of a board; write camera.json."""
    board = parse_board(board_spec)
    flags = parse_calibration_flags(flag_names)
    paths = expand_image_paths(images)
    if not Path(out_path).resolve().parent.is_dir():
        raise CalibrationError(f"--out {out_path}: its folder does not exist; create it first")
    views: list[tuple[str, np.ndarray | None]] = [
        (p, cv2.imread(p, cv2.IMREAD_GRAYSCALE)) for p in paths
    ]
    result = calibrate(views, board, flags)
    _report(result)
    try:
        write_camera_json(out_path, result.camera)
    except OSError as err:
        raise click.FileError(out_path, hint=err.strerror or str(err)) from None
    click.echo(f"wrote {out_path}")
