"""``vesselmotion compare | repeatability | verification-report | stats``: the analysis tools.

Each prints a table; ``--json FILE`` writes the figures (SI units, analysis/report_json.py)
and ``--html FILE`` a report with Plotly figures. Formats: docs/formats-analysis.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from ..analysis.align import AlignOptions
from ..analysis.compare import CompareOptions, Comparison, compare, measured_scale
from ..analysis.figures import comparison_figures, repeatability_figure, spectrum_figure, verification_figures
from ..analysis.repeatability import Repeatability, aligned_on_first, repeatability
from ..analysis.report_json import clean, comparison_to_dict, repeatability_to_dict, verification_to_dict
from ..analysis.summary import MotionSummary, summarise
from ..analysis.verification_report import (PROTOTYPE_CRITERION_M, StaticMeasurement, VerificationRow,
                                            static_displacement, verification_rows)
from ..formats.motions import read_motions
from ..formats.reference import ReferenceOptions, parse_signs, read_reference
from ..formats.verification_pairs import read_pairs
from ..motion.series import DOFS, TRANSLATION_DOFS
from . import main
from .report_output import write_html, write_json

__all__ = ["format_comparison", "format_repeatability", "format_verification", "format_stats"]


def _dofs(text: str | None) -> tuple[str, ...] | None:
    if not text:
        return None
    names = tuple(d.strip() for d in text.split(",") if d.strip())
    bad = [d for d in names if d not in DOFS]
    if bad:
        raise click.BadParameter(f"unknown DOF {', '.join(bad)}; use {', '.join(DOFS)}", param_hint="--dofs")
    return names


def _show(dof: str, value: float | None, digits: int = 3) -> str:
    """A value in m or deg shown in mm or deg."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value * 1000:.{digits}f}" if dof in TRANSLATION_DOFS else f"{value:.{digits + 1}f}"


def _unit(dof: str) -> str:
    return "mm" if dof in TRANSLATION_DOFS else "deg"


def _num(value: float | None, fmt: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, fmt)


def format_comparison(cmp: Comparison) -> str:
    """The comparison table: one row per DOF, mm and deg."""
    c = cmp.clock
    drift = f"drift {c.drift_ppm:+.1f} ppm ({c.n_windows} windows)" if c.n_windows else f"drift {c.drift_ppm:+.1f} ppm"
    lines = [f"clock: lag {c.lag_s:+.4f} s (add to the reference's times), {drift}, "
             f"correlation {_num(c.correlation, '.4f')}; {cmp.t_s.size} common frames"]
    bands = [b.name for b in next(iter(cmp.dofs.values())).bands] if cmp.dofs else []
    head = f"{'dof':<6}{'unit':>5}{'n':>8}{'rmse':>10}{'bias':>10}{'err sd':>10}{'corr':>8}{'gain':>8}"
    head += "".join(f"{'|H| ' + b:>16}{'coh':>6}" for b in bands)
    lines += [head, "-" * len(head)]
    for d, m in cmp.dofs.items():
        row = (f"{d:<6}{_unit(d):>5}{m.n:>8}{_show(d, m.rmse):>10}{_show(d, m.bias):>10}{_show(d, m.error_std):>10}"
               f"{_num(m.correlation, '.4f'):>8}{_num(m.gain, '.4f'):>8}")
        by_name = {b.name: b for b in m.bands}
        for b in bands:
            t = by_name.get(b)
            row += f"{_num(t.gain if t else None, '.4f'):>16}{_num(t.coherence if t else None, '.2f'):>6}"
        lines.append(row)
    lines += [f"note: {n}" for n in cmp.notes]
    lines.append("gain = slope of measured on reference; |H| = |sum Pxy| / sum Pxx over the band (H1)")
    return "\n".join(lines)


def _outputs(html_path, json_path, title: str, table: str, figures_fn, body_fn) -> None:
    if json_path:
        write_json(json_path, body_fn())
    if html_path:
        write_html(html_path, title, table, figures_fn())


_common_outputs = [
    click.option("--html", "html_path", type=click.Path(dir_okay=False), help="Write an HTML report with figures."),
    click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the figures as JSON."),
]


def _with_outputs(fn):
    for opt in reversed(_common_outputs):
        fn = opt(fn)
    return fn


@main.command("compare")
@click.argument("motions", type=click.Path(exists=True, dir_okay=False))
@click.argument("reference", type=click.Path(exists=True, dir_okay=False))
@click.option("--dofs", help="Comma-separated DOFs to compare (default: all the two files share).")
@click.option("--length-unit", type=click.Choice(["m", "cm", "mm"]), help="The reference's length unit.")
@click.option("--angle-unit", type=click.Choice(["deg", "rad"]), help="The reference's angle unit.")
@click.option("--time-unit", type=click.Choice(["s", "ms"]), help="The reference's time unit.")
@click.option("--reference-scale", type=click.Choice(["model", "prototype"]), help="Scale of the reference's values.")
@click.option("--scale", type=float, help="N of the 1:N model (scale conversion and band placement).")
@click.option("--signs", help="Sign factors taking the reference to our axes, e.g. 'sway=-1,yaw=-1'.")
@click.option("--lag", "lag_s", type=float, help="Use this lag (s, added to the reference's times) instead of estimating it.")
@click.option("--drift-ppm", type=float, help="Use this clock drift (ppm) instead of estimating it.")
@click.option("--no-drift", is_flag=True, help="Estimate the lag only (drift 0).")
@click.option("--max-lag", "max_lag_s", type=float, help="Search lags within ±this (s).")
@_with_outputs
def compare_command(motions, reference, dofs, length_unit, angle_unit, time_unit, reference_scale, scale, signs,
                    lag_s, drift_ppm, no_drift, max_lag_s, html_path, json_path):
    """Compare MOTIONS with a REFERENCE system's CSV: lag, drift, RMSE, bias, correlation, gain."""
    ref_opts = ReferenceOptions(length_unit, angle_unit, time_unit, reference_scale, None,
                                parse_signs(signs, "--signs", "") if signs else None)
    align = AlignOptions(max_lag_s=max_lag_s, estimate_drift=not no_drift, lag_s=lag_s,
                         drift=None if drift_ppm is None else drift_ppm * 1e-6)
    cmp = compare(read_motions(motions), read_reference(reference, ref_opts),
                  CompareOptions(dofs=_dofs(dofs), align=align, scale=scale))
    table = format_comparison(cmp)
    click.echo(table)
    _outputs(html_path, json_path, f"{Path(motions).name} vs {Path(reference).name}", table,
             lambda: comparison_figures(cmp), lambda: comparison_to_dict(cmp))


def format_repeatability(result: Repeatability, labels: list[str]) -> str:
    lines = [f"{'dof':<6}{'unit':>5}{'resolution':>12}{'spread':>10}{'noise/run':>11}   (mean pairwise RMSE after alignment)"]
    for d, v in result.resolution.items():
        lines.append(f"{d:<6}{_unit(d):>5}{_show(d, v):>12}{_show(d, result.spread[d]):>10}"
                     f"{_show(d, result.noise_per_run[d]):>11}")
    lines.append("pairs:")
    for p in result.pairs:
        rm = "  ".join(f"{d} {_show(d, v)}" for d, v in p.rmse.items())
        lines.append(f"  {labels[p.i]} / {labels[p.j]}: lag {p.clock.lag_s:+.4f} s, {p.n} frames; rmse {rm}")
    return "\n".join(lines)


@main.command("repeatability")
@click.argument("runs", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--dofs", help="Comma-separated DOFs (default: those measured in every run).")
@click.option("--drift", is_flag=True, help="Also fit a clock drift between runs.")
@_with_outputs
def repeatability_command(runs, dofs, drift, html_path, json_path):
    """Resolution per DOF from repeated RUNS of one condition (mean pairwise RMSE, the study's Table 7)."""
    series = [read_motions(p) for p in runs]
    labels = [Path(p).name for p in runs]
    result = repeatability(series, _dofs(dofs), AlignOptions(estimate_drift=drift))
    table = format_repeatability(result, labels)
    click.echo(table)

    def figures():
        import numpy as np

        times = aligned_on_first(series, result)
        values = [np.where(s.ok[:, None], s.motions, np.nan) for s in series]
        return [repeatability_figure(times, values, result, labels)]

    _outputs(html_path, json_path, "repeatability", table, figures, lambda: repeatability_to_dict(result, labels))


def format_verification(rows: list[VerificationRow], scale: float | None, criterion_m: float) -> str:
    proto = "prototype" if scale else "full scale"
    head = (f"{'dof':<6}{'known':>10}{'measured':>12}{'error':>10}{'error %':>9}{'study %':>8}"
            f"{'err ' + proto:>18}{'<= ' + format(criterion_m, 'g') + ' m':>10}  source")
    lines = [f"static verification ({'1:' + format(scale, 'g') + ' model' if scale else 'full scale'}); "
             "mm and deg (error at prototype in m)", head, "-" * len(head)]
    for r in rows:
        meets = "-" if r.meets_criterion is None else ("yes" if r.meets_criterion else "NO")
        err_p = "-" if not math.isfinite(r.error) else (f"{r.error_prototype:+.4f} m" if not r.is_rotation
                                                        else f"{r.error_prototype:+.4f} deg")
        study = "-" if r.study_percent is None else f"{r.study_percent:.2f}"
        lines.append(f"{r.dof:<6}{_show(r.dof, r.known, 1):>10}{_show(r.dof, r.measured):>12}{_show(r.dof, r.error):>10}"
                     f"{_num(r.error_percent, '.3f'):>9}{study:>8}{err_p:>18}{meets:>10}  {r.label}")
    return "\n".join(lines)


@main.command("verification-report")
@click.argument("pairs", type=click.Path(exists=True, dir_okay=False))
@click.option("--scale", type=float, help="N of the 1:N model (overrides the pairs file's '# scale:').")
@click.option("--criterion", "criterion_m", type=float, default=PROTOTYPE_CRITERION_M, show_default=True,
              help="Translation accuracy criterion at prototype scale, m.")
@_with_outputs
def verification_command(pairs, scale, criterion_m, html_path, json_path):
    """% error table of static tests from a PAIRS file (motions file, known displacement per DOF)."""
    spec = read_pairs(pairs)
    n = scale if scale is not None else spec.scale
    cache: dict = {}
    measurements = []
    for row in spec.rows:
        if row.motions not in cache:
            cache[row.motions] = read_motions(row.motions)
        series = cache[row.motions]
        value, spread, frames = static_displacement(series, row.start_s, row.end_s)
        window = "" if row.start_s is None and row.end_s is None else f" [{row.start_s or ''}-{row.end_s or ''} s]"
        measurements.append(StaticMeasurement(f"{row.motions.name}{window}", row.known, value, spread, frames))
    rows = verification_rows(measurements, n, criterion_m)
    table = format_verification(rows, n, criterion_m)
    click.echo(table)
    _outputs(html_path, json_path, "static verification", table, lambda: verification_figures(rows, criterion_m),
             lambda: verification_to_dict(rows, n, criterion_m))


def format_stats(summaries: dict[str, MotionSummary]) -> str:
    head = (f"{'dof':<6}{'unit':>5}{'n':>7}{'max':>10}{'min':>10}{'p-p':>10}{'rms':>10}{'2√m0':>10}"
            f"{'2√m0 spec':>10}{'H1/3 / 2':>10}{'waves':>7}{'Tz s':>8}{'long-wave':>11}{'wind-wave':>11}")
    lines = [head, "-" * len(head)]
    for d, s in summaries.items():
        bands = {b.name: b.significant_amplitude for b in s.bands}
        z = s.zero_crossing
        lines.append(f"{d:<6}{_unit(d):>5}{s.n:>7}{_show(d, s.max):>10}{_show(d, s.min):>10}{_show(d, s.peak_to_peak):>10}"
                     f"{_show(d, s.rms):>10}{_show(d, s.significant_amplitude):>10}"
                     f"{_show(d, s.spectral_significant_amplitude):>10}{_show(d, z.significant_amplitude):>10}"
                     f"{z.n_waves:>7}{_num(z.t_z_s, '.2f'):>8}{_show(d, bands.get('long_wave')):>11}"
                     f"{_show(d, bands.get('wind_wave')):>11}")
    lines.append("2√m0: significant amplitude from the variance; spec: from the Welch spectrum; H1/3 / 2: from "
                 "zero-up-crossing waves; band columns: 2√m0 of the band (long-wave 30-300 s prototype)")
    return "\n".join(lines)


@main.command("stats")
@click.argument("motions", type=click.Path(exists=True, dir_okay=False))
@click.option("--scale", type=float, help="N of the 1:N model when the file is at model scale (places the bands).")
@click.option("--segment", "segment_s", type=float, help="Welch segment length, s (default 600 s prototype).")
@_with_outputs
def stats_command(motions, scale, segment_s, html_path, json_path):
    """Motion statistics and spectra per DOF: max, p-p, RMS, significant amplitude three ways, bands."""
    series = read_motions(motions)
    label, _ = measured_scale(series.meta)
    n = 1.0 if label == "prototype" or scale is None else scale
    summaries = summarise(series, n, segment_s)
    table = format_stats(summaries)
    click.echo(table)
    _outputs(html_path, json_path, f"statistics of {Path(motions).name}", table,
             lambda: [spectrum_figure(summaries)], lambda: clean({"scale": n, "dofs": {d: s.to_dict() for d, s in summaries.items()}}))


from . import ukc as _ukc  # noqa: E402,F401  (the ukc command, in its own module)
