"""``vesselmotion ukc``: under-keel clearance of a motions record (analysis/ukc.py)."""

from __future__ import annotations

import math
from pathlib import Path

import click
import numpy as np

from ..analysis.figures import ukc_figure
from ..analysis.report_json import ukc_to_dict
from ..analysis.ukc import CORNER_NAMES, HullGeometry, UkcInputs, UkcResult, tide_at, ukc
from ..formats.levels import read_levels
from ..formats.motions import read_motions
from . import main
from .report_output import write_html, write_json


def _tide(text: str, t_s: np.ndarray) -> tuple[np.ndarray, str]:
    """A constant level (a number) or a levels CSV interpolated at the motions' times."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if math.isfinite(value):
        return np.full(t_s.shape, value), f"constant {value:g} m"
    if not Path(text).is_file():
        raise click.BadParameter(f"{text!r} is neither a number (m above chart datum) nor a levels CSV file",
                                 param_hint="--tide")
    tide_t, level = read_levels(text)
    return tide_at(t_s, tide_t, level), f"{Path(text).name} ({tide_t.size} levels)"


def format_ukc(result: UkcResult, inputs: UkcInputs, tide_text: str, threshold_m: float | None) -> str:
    low = result.minimum()
    hull = inputs.hull
    lines = [f"depth {inputs.depth_m:g} m below chart datum, tide {tide_text}, draft {inputs.draft_m:g} m; hull "
             f"{hull.length_m:g} x {hull.beam_m:g} m, KG {inputs.kg_m:g} m, LCG {hull.lcg_m:g} m, "
             f"bilge radius {hull.bilge_radius_m:g} m"]
    if low is None:
        return "\n".join(lines + ["no measured frame: no UKC"])
    static = inputs.depth_m + float(np.nanmean(result.tide_m)) - inputs.draft_m
    lines += [f"static UKC (mean tide)   {static:.3f} m",
              f"least UKC                {low[0]:.3f} m at t = {low[1]:.2f} s ({low[2]} bilge corner)",
              f"largest keel sinkage     {np.nanmax(result.sinkage_m):.3f} m",
              f"frames                   {int(np.isfinite(result.ukc_m).sum())} measured of {result.t_s.size}"]
    if threshold_m is not None:
        lines.append(f"below {threshold_m:g} m           {100 * result.fraction_below(threshold_m):.2f} % of measured frames")
    return "\n".join(lines)


def _write_csv(path: str, result: UkcResult) -> None:
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write("t,ukc,sinkage,tide,corner\n")
        for t, u, s, h, c in zip(result.t_s, result.ukc_m, result.sinkage_m, result.tide_m, result.corner):
            ok = math.isfinite(u)
            fh.write(f"{t:.6f},{f'{u:.6f}' if ok else ''},{f'{s:.6f}' if ok else ''},{h:.6f},"
                     f"{CORNER_NAMES[int(c)] if ok else ''}\n")


@main.command("ukc")
@click.argument("motions", type=click.Path(exists=True, dir_okay=False))
@click.option("--depth", "depth_m", type=float, required=True, help="Depth of the berth's bed below chart datum, m.")
@click.option("--draft", "draft_m", type=float, required=True, help="Static draft, m.")
@click.option("--length", "length_m", type=float, required=True, help="Length of the flat keel, m.")
@click.option("--beam", "beam_m", type=float, required=True, help="Beam of the flat bottom, m.")
@click.option("--tide", "tide", required=True, help="Water level above chart datum: a number (m) or a levels CSV.")
@click.option("--kg", "kg_m", type=float, help="Height of the CoG above the keel, m (default: the draft).")
@click.option("--lcg", "lcg_m", type=float, default=0.0, show_default=True, help="CoG forward of the keel's mid-length, m.")
@click.option("--bilge-radius", "bilge_m", type=float, default=0.0, show_default=True, help="Bilge radius, m.")
@click.option("--threshold", "threshold_m", type=float, help="UKC alarm threshold, m (time below it is reported).")
@click.option("--out", "out_csv", type=click.Path(dir_okay=False), help="Write t,ukc,sinkage,tide,corner per frame.")
@click.option("--html", "html_path", type=click.Path(dir_okay=False), help="Write an HTML report with the UKC plot.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the summary as JSON.")
def ukc_command(motions, depth_m, draft_m, length_m, beam_m, tide, kg_m, lcg_m, bilge_m, threshold_m, out_csv,
                html_path, json_path):
    """Under-keel clearance per frame: depth + tide - draft - sinkage of the keel's lowest corner.

    Lengths at the motions' scale (model or prototype, as the file is).
    """
    series = read_motions(motions)
    inputs = UkcInputs(depth_m, draft_m, HullGeometry(length_m, beam_m, kg_m, lcg_m, bilge_m))
    tide_m, tide_text = _tide(tide, series.t_s)
    values = np.where(series.ok[:, None], series.motions, np.nan)
    result = ukc(series.t_s, values, inputs, tide_m)
    table = format_ukc(result, inputs, tide_text, threshold_m)
    click.echo(table)
    if out_csv:
        _write_csv(out_csv, result)
    if json_path:
        write_json(json_path, ukc_to_dict(result, threshold_m))
    if html_path:
        write_html(html_path, f"UKC of {Path(motions).name}", table, [ukc_figure(result, threshold_m)])
