"""Plotly figures of the analyses, as plain dicts (``{"data": [...], "layout": {...}}``).

Pure: no plotly import here. The dicts are Plotly's JSON figure schema, so the CLI writes
them to HTML with ``plotly.io.to_html`` and the dashboard draws them with plotly.js
(``Plotly.newPlot(div, fig.data, fig.layout)``). NaN becomes ``None`` (a break in a line).
Long records are thinned to at most :data:`MAX_POINTS` points per line (every k-th
sample: a report figure, not a measurement).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from ..motion.series import DOF_UNITS, DOFS, TRANSLATION_DOFS
from .compare import Comparison
from .repeatability import Repeatability
from .summary import MotionSummary
from .ukc import UkcResult
from .verification_report import PROTOTYPE_CRITERION_M, VerificationRow

__all__ = ["MAX_POINTS", "comparison_figures", "repeatability_figure", "verification_figures",
           "spectrum_figure", "ukc_figure"]

MAX_POINTS = 5000


def _list(a) -> list:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(a, dtype=float).tolist()]


def _thin(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / MAX_POINTS)))


def _axis(k: int, key: str) -> str:
    return key if k == 0 else f"{key}{k + 1}"


def _stacked_layout(title: str, labels: Sequence[str], x_title: str) -> dict:
    layout = {"title": {"text": title}, "grid": {"rows": len(labels), "columns": 1, "pattern": "independent"},
              "height": 220 * len(labels) + 80, "legend": {"orientation": "h"}}
    for k, label in enumerate(labels):
        layout[_axis(k, "yaxis")] = {"title": {"text": label}}
        layout[_axis(k, "xaxis")] = {"title": {"text": x_title if k == len(labels) - 1 else ""}}
    return layout


def _display(dof: str) -> tuple[float, str]:
    """Factor and unit to show a DOF in: mm for translations, deg for rotations."""
    return (1000.0, "mm") if dof in TRANSLATION_DOFS else (1.0, "deg")


def comparison_figures(cmp: Comparison) -> list[dict]:
    """Measured and reference overlaid per DOF, and the transfer gain |H| per band."""
    dofs = list(cmp.dofs)
    data = []
    sl = _thin(cmp.t_s.size)
    for k, d in enumerate(dofs):
        factor, unit = _display(d)
        j = DOFS.index(d)
        for name, values, color in (("reference", cmp.reference, "#888"), ("measured", cmp.measured, "#1f77b4")):
            data.append({"type": "scatter", "mode": "lines", "name": name, "legendgroup": name, "showlegend": k == 0,
                         "x": _list(cmp.t_s[sl]), "y": _list(values[sl, j] * factor), "line": {"color": color},
                         "xaxis": _axis(k, "x"), "yaxis": _axis(k, "y")})
    series = {"data": data, "layout": _stacked_layout(
        f"measured vs reference (lag {cmp.clock.lag_s:.4f} s, drift {cmp.clock.drift_ppm:.1f} ppm)",
        [f"{d} [{_display(d)[1]}]" for d in dofs], "t [s] (measured clock)")}
    bars = []
    for band in sorted({b.name for c in cmp.dofs.values() for b in c.bands}):
        bars.append({"type": "bar", "name": band, "x": dofs,
                     "y": [next((b.gain for b in cmp.dofs[d].bands if b.name == band), None) for d in dofs]})
    bars.append({"type": "bar", "name": "regression", "x": dofs, "y": [cmp.dofs[d].gain for d in dofs]})
    gain = {"data": [{**b, "y": [v if v is None or math.isfinite(v) else None for v in b["y"]]} for b in bars],
            "layout": {"title": {"text": "amplitude gain measured / reference"}, "barmode": "group",
                       "yaxis": {"title": {"text": "|H|"}},
                       "shapes": [{"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": 1, "y1": 1,
                                   "line": {"dash": "dot"}}]}}
    return [series, gain]


def repeatability_figure(times: Sequence[np.ndarray], motions: Sequence[np.ndarray], result: Repeatability,
                         labels: Sequence[str] | None = None) -> dict:
    """The runs overlaid on the first run's clock, one panel per assessed DOF."""
    dofs = list(result.resolution)
    names = list(labels) if labels is not None else [f"run {i + 1}" for i in range(len(times))]
    data = []
    for k, d in enumerate(dofs):
        factor, _ = _display(d)
        j = DOFS.index(d)
        for r, (t, m) in enumerate(zip(times, motions)):
            sl = _thin(len(t))
            data.append({"type": "scatter", "mode": "lines", "name": names[r], "legendgroup": names[r],
                         "showlegend": k == 0, "x": _list(t[sl]), "y": _list(m[sl, j] * factor),
                         "xaxis": _axis(k, "x"), "yaxis": _axis(k, "y")})
    labels_y = [f"{d} [{_display(d)[1]}] (res. {result.resolution[d] * _display(d)[0]:.3g})" for d in dofs]
    return {"data": data, "layout": _stacked_layout("runs overlaid (aligned on run 1)", labels_y, "t [s]")}


def verification_figures(rows: Iterable[VerificationRow], criterion_prototype_m: float = PROTOTYPE_CRITERION_M) -> list[dict]:
    """|error| against |displacement| (prototype, log-log, with the criterion line) and % error, per DOF."""
    rows = [r for r in rows if math.isfinite(r.error)]
    figs = []
    for rotation in (False, True):
        mine = [r for r in rows if r.is_rotation == rotation]
        if not mine:
            continue
        unit = "deg" if rotation else "m (prototype)"
        abs_data, pct_data = [], []
        for d in [d for d in DOFS if any(r.dof == d for r in mine)]:
            pts = sorted((abs(r.known_prototype), abs(r.error_prototype), r.error_percent) for r in mine if r.dof == d)
            x = [p[0] for p in pts]
            abs_data.append({"type": "scatter", "mode": "lines+markers", "name": d, "x": x, "y": [p[1] for p in pts]})
            pct_data.append({"type": "scatter", "mode": "lines+markers", "name": d, "x": x, "y": [p[2] for p in pts]})
        shapes = [] if rotation else [{"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": criterion_prototype_m,
                                       "y1": criterion_prototype_m, "line": {"color": "red", "dash": "dash"}}]
        annotations = [] if rotation else [{"xref": "paper", "x": 0.01, "y": math.log10(criterion_prototype_m),
                                            "text": f"criterion {criterion_prototype_m:g} m", "showarrow": False,
                                            "yanchor": "bottom", "xanchor": "left"}]
        kind = "rotations" if rotation else "translations"
        figs.append({"data": abs_data, "layout": {
            "title": {"text": f"static tests, {kind}: |error| against displacement"},
            "xaxis": {"type": "log", "title": {"text": f"|known displacement| [{unit}]"}},
            "yaxis": {"type": "log", "title": {"text": f"|error| [{unit}]"}},
            "shapes": shapes, "annotations": annotations}})
        figs.append({"data": pct_data, "layout": {
            "title": {"text": f"static tests, {kind}: error in % of the displacement"},
            "xaxis": {"type": "log", "title": {"text": f"|known displacement| [{unit}]"}},
            "yaxis": {"type": "log", "title": {"text": "error [%]"}}}})
    return figs


def spectrum_figure(summaries: dict[str, MotionSummary]) -> dict:
    """Welch spectra of the DOFs that have one, the band edges marked, one panel per DOF."""
    have = [d for d, s in summaries.items() if s.spectrum is not None]
    data, shapes = [], []
    for k, d in enumerate(have):
        spec = summaries[d].spectrum
        keep = spec.f_hz > 0
        data.append({"type": "scatter", "mode": "lines", "name": d, "x": _list(spec.f_hz[keep]),
                     "y": _list(spec.psd[keep]), "xaxis": _axis(k, "x"), "yaxis": _axis(k, "y")})
        for band in summaries[d].bands:
            if band.f_lo_hz > 0:
                shapes.append({"type": "line", "xref": _axis(k, "x"), "yref": f"{_axis(k, 'y')} domain",
                               "x0": band.f_lo_hz, "x1": band.f_lo_hz, "y0": 0, "y1": 1, "line": {"dash": "dot"}})
    layout = _stacked_layout("variance density spectra (Welch)", [f"{d} [{DOF_UNITS[d]}²/Hz]" for d in have], "f [Hz]")
    for k in range(len(have)):
        layout[_axis(k, "xaxis")]["type"] = "log"
        layout[_axis(k, "yaxis")]["type"] = "log"
    layout["shapes"] = shapes
    return {"data": data, "layout": layout}


def ukc_figure(result: UkcResult, threshold_m: float | None = None) -> dict:
    """UKC against time, with the threshold line when given."""
    sl = _thin(result.t_s.size)
    data = [{"type": "scatter", "mode": "lines", "name": "UKC", "x": _list(result.t_s[sl]), "y": _list(result.ukc_m[sl])}]
    shapes = [] if threshold_m is None else [{"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": threshold_m,
                                              "y1": threshold_m, "line": {"color": "red", "dash": "dash"}}]
    return {"data": data, "layout": {"title": {"text": "under-keel clearance"}, "shapes": shapes,
                                     "xaxis": {"title": {"text": "t [s]"}}, "yaxis": {"title": {"text": "UKC [m]"}}}}
