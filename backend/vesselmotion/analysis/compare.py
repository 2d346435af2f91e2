"""A measured motions record against a reference system's record of the same test.

Steps (:func:`compare`):

1. **Scale**: the reference is brought to the measured record's scale by Froude's law
   (lengths x N, times x sqrt(N) from model to prototype; :func:`reference_at_scale`).
2. **Clock**: lag and drift by cross-correlation (:mod:`.align`).
3. **Common times**: the reference is interpolated linearly onto the measured frames'
   times, mapped to its clock; frames where either has no value are left out.
4. **Per DOF** (x = reference, y = measured; m or deg):
   ``bias = mean(y - x)``; ``rmse = sqrt(mean((y - x)**2))`` (the bias included);
   ``error_std`` = the standard deviation of ``y - x``; ``correlation`` = Pearson's r;
   ``gain`` and ``offset`` = the least-squares line ``y = gain * x + offset`` (ordinary
   regression of measured on reference: noise on the *reference* would bias the gain
   low by ``var(noise) / var(x)``; noise on the measured record does not). Angle
   differences are wrapped into (-180, 180].
5. **Transfer function per frequency band**: Welch auto- and cross-spectra of x and y
   (:func:`~vesselmotion.analysis.spectra.welch_cross_spectrum`) summed over the band's bins:
   ``|H| = |sum Pxy| / sum Pxx`` (the H1 estimator, unbiased by noise on the measured
   record; ``sqrt(Pyy / Pxx)`` is not used because measurement noise inflates it),
   ``phase_deg = angle(sum Pxy)`` (negative when the measured record lags), and the band's
   ``coherence = |sum Pxy|**2 / (sum Pxx * sum Pyy)``. ``|H| = 1`` is a perfect amplitude
   match; with coherence below ~0.5 the band holds too little common motion to judge.
   Default bands: the long-wave and wind-wave bands of :func:`~vesselmotion.analysis.spectra.band_limits_hz`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..formats.reference import ReferenceSeries
from ..motion.froude import length_factor, time_factor
from ..motion.series import DOF_UNITS, DOFS, MotionSeries
from .align import AlignOptions, ClockFit, fit_clock
from .errors import AnalysisError
from .sampling import default_max_gap_s, interpolate_at, median_step_s
from .spectra import band_limits_hz, welch_cross_spectrum

__all__ = ["CompareOptions", "BandTransfer", "DofComparison", "Comparison", "measured_scale",
           "reference_at_scale", "error_metrics", "band_transfer", "compare"]


@dataclass(frozen=True)
class CompareOptions:
    """Options of :func:`compare`.

    Attributes
    ----------
    dofs : tuple of str, optional
        DOFs to compare (default: all that both records have).
    align : AlignOptions
    scale : float, optional
        N of the 1:N model: converts the reference to the measured scale when their
        declared scales differ, and puts the default bands at model scale. Taken from the
        motions file's ``# scale: prototype (1:N Froude)`` or the reference's
        ``model_scale`` when not given.
    bands_hz : mapping of name -> (f_lo_hz, f_hi_hz), optional
        Bands of the transfer function (default: long-wave and wind-wave at the scale).
    segment_s : float, optional
        Welch segment (default: 600 s prototype, at most a quarter of the record:
        :func:`~vesselmotion.analysis.spectra.welch_spectrum`).
    """

    dofs: tuple[str, ...] | None = None
    align: AlignOptions = field(default_factory=AlignOptions)
    scale: float | None = None
    bands_hz: Mapping[str, tuple[float, float]] | None = None
    segment_s: float | None = None


@dataclass(frozen=True)
class BandTransfer:
    """Transfer function measured/reference over one band (module docstring, step 5)."""

    name: str
    f_lo_hz: float
    f_hi_hz: float
    gain: float
    phase_deg: float
    coherence: float
    reference_m0: float
    measured_m0: float


@dataclass(frozen=True)
class DofComparison:
    """One DOF's agreement (module docstring, step 4); values in m or deg (``unit``)."""

    dof: str
    unit: str
    n: int
    rmse: float
    bias: float
    error_std: float
    correlation: float
    gain: float
    offset: float
    bands: tuple[BandTransfer, ...] = ()


@dataclass(frozen=True)
class Comparison:
    """The outcome of :func:`compare`.

    ``t_s`` (n,) are the measured frames' times with both values; ``measured`` and
    ``reference`` (n, 6) the two records there (NaN for a DOF not compared). ``band_scale``
    is the N at which the default bands were placed (1: full or prototype scale).
    """

    clock: ClockFit
    dofs: dict[str, DofComparison]
    t_s: np.ndarray
    measured: np.ndarray
    reference: np.ndarray
    band_scale: float
    notes: tuple[str, ...] = ()


_PROTOTYPE = re.compile(r"prototype\s*\(\s*1\s*:\s*([0-9.eE+-]+)")


def measured_scale(meta: Mapping) -> tuple[str, float | None]:
    """``("prototype", N)`` for a motions file marked ``# scale: prototype (1:N Froude)``, else ``("model", None)``."""
    text = str(meta.get("scale", ""))
    if not text.startswith("prototype"):
        return "model", None
    found = _PROTOTYPE.search(text)
    return "prototype", (float(found.group(1)) if found else None)


def reference_at_scale(ref: ReferenceSeries, target: str, scale: float | None) -> ReferenceSeries:
    """The reference at ``target`` ("model" or "prototype") scale, Froude-scaled by N = ``scale``.

    A reference without a declared scale is taken to be at ``target`` already.
    """
    if ref.scale is None or ref.scale == target:
        return ref
    n = scale if scale is not None else ref.model_scale
    if n is None:
        raise AnalysisError(f"{ref.source} is at {ref.scale} scale and the motions at {target} scale: give the "
                            "model scale N (--scale, or '# model_scale: N' in the reference)")
    up = target == "prototype"
    lf = length_factor(n) if up else 1.0 / length_factor(n)
    tf = time_factor(n) if up else 1.0 / time_factor(n)
    motions = np.array(ref.motions)
    motions[:, :3] *= lf
    return replace(ref, t_s=ref.t_s * tf, motions=motions, scale=target)


def _wrapped(err: np.ndarray, dof: str) -> np.ndarray:
    return (err + 180.0) % 360.0 - 180.0 if DOF_UNITS[dof] == "deg" else err


def error_metrics(x: np.ndarray, y: np.ndarray, dof: str) -> DofComparison:
    """Agreement of measured ``y`` with reference ``x`` (module docstring, step 4), NaN pairs ignored."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    if n < 3:
        nan = math.nan
        return DofComparison(dof, DOF_UNITS[dof], n, nan, nan, nan, nan, nan, nan)
    err = _wrapped(y - x, dof)
    dx, dy = x - x.mean(), y - y.mean()
    sxx, syy = float(dx @ dx), float(dy @ dy)
    corr = float(dx @ dy) / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else math.nan
    gain = float(dx @ dy) / sxx if sxx > 0 else math.nan
    offset = float(y.mean() - gain * x.mean()) if sxx > 0 else math.nan
    return DofComparison(dof, DOF_UNITS[dof], n, float(np.sqrt(np.mean(err**2))), float(err.mean()),
                         float(err.std()), corr, gain, offset)


def band_transfer(t_s, x, y, bands_hz: Mapping[str, tuple[float, float]],
                  segment_s: float | None = None, scale: float = 1.0) -> tuple[BandTransfer, ...]:
    """Transfer function of ``y`` (measured) over ``x`` (reference) per band (module docstring, step 5)."""
    cs = welch_cross_spectrum(t_s, x, y, segment_s, scale)
    out = []
    nyquist = 0.5 / cs.dt_s
    for name, (lo, hi) in bands_hz.items():
        if lo >= nyquist:
            continue
        sel = (cs.f_hz >= lo) & (cs.f_hz < hi)
        sxx, syy = float(cs.pxx[sel].sum()), float(cs.pyy[sel].sum())
        sxy = complex(cs.pxy[sel].sum())
        ok = sxx > 0 and syy > 0
        out.append(BandTransfer(name, float(lo), float(hi), abs(sxy) / sxx if sxx > 0 else math.nan,
                                math.degrees(np.angle(sxy)) if ok else math.nan,
                                abs(sxy) ** 2 / (sxx * syy) if ok else math.nan,
                                sxx * cs.df_hz, syy * cs.df_hz))
    return tuple(out)


def _shared_dofs(measured: MotionSeries, ref: ReferenceSeries, wanted) -> tuple[str, ...]:
    have = [d for d in ref.dofs if np.any(np.isfinite(measured.dof(d)))]
    if wanted is not None:
        bad = [d for d in wanted if d not in DOFS]
        if bad:
            raise AnalysisError(f"unknown DOF {', '.join(bad)}; use {', '.join(DOFS)}")
        missing = [d for d in wanted if d not in have]
        if missing:
            raise AnalysisError(f"cannot compare {', '.join(missing)}: not in both records "
                                f"(reference has {', '.join(ref.dofs)})")
        have = [d for d in DOFS if d in wanted]
    if not have:
        raise AnalysisError(f"no DOF in common: the reference has {', '.join(ref.dofs)} and the motions "
                            "have no measured value of them")
    return tuple(have)


def _scales(measured: MotionSeries, ref: ReferenceSeries, options: CompareOptions) -> tuple[ReferenceSeries, float, list]:
    """The reference at the measured scale, the N at which the bands are placed, and notes."""
    label, n_file = measured_scale(measured.meta)
    n = options.scale if options.scale is not None else (n_file or ref.model_scale)
    ref = reference_at_scale(ref, label, n)
    notes = []
    if label == "prototype":
        band_scale = 1.0
    elif n is None:
        band_scale = 1.0
        notes.append("no model scale known: the bands are placed at full scale (give --scale N for a 1:N model)")
    else:
        band_scale = float(n)
    return ref, band_scale, notes


def compare(measured: MotionSeries, reference: ReferenceSeries, options: CompareOptions = CompareOptions()) -> Comparison:
    """Compare a measured record with a reference record (module docstring).

    Raises
    ------
    AnalysisError
        When the records share no DOF, cannot be aligned or have no common time.
    """
    ref, band_scale, notes = _scales(measured, reference, options)
    dofs = _shared_dofs(measured, ref, options.dofs)
    cols = [DOFS.index(d) for d in dofs]
    ok = measured.ok
    t_m, x_m = measured.t_s[ok], measured.motions[ok]
    clock = fit_clock(t_m, x_m[:, cols], ref.t_s, ref.motions[:, cols], options.align)
    on_ref = interpolate_at(ref.t_s, ref.motions, clock.reference_time(t_m),
                            default_max_gap_s(median_step_s(ref.t_s)))
    both = np.any(np.isfinite(on_ref[:, cols]) & np.isfinite(x_m[:, cols]), axis=1)
    if np.count_nonzero(both) < 3:
        raise AnalysisError("after alignment the records have fewer than 3 common times: they do not overlap")
    t = t_m[both]
    meas, refv = np.full((t.size, 6), np.nan), np.full((t.size, 6), np.nan)
    meas[:, cols], refv[:, cols] = x_m[both][:, cols], on_ref[both][:, cols]
    bands = dict(options.bands_hz) if options.bands_hz is not None else \
        {k: v for k, v in band_limits_hz(band_scale).items() if k != "very_low"}
    out = {}
    for d, k in zip(dofs, cols):
        metrics = error_metrics(refv[:, k], meas[:, k], d)
        out[d] = replace(metrics, bands=_bands_or_none(t, refv[:, k], meas[:, k], bands,
                                                       (options.segment_s, band_scale)))
    return Comparison(clock, out, t, meas, refv, band_scale, tuple(notes))


def _bands_or_none(t, x, y, bands, segment: tuple[float | None, float]) -> tuple[BandTransfer, ...]:
    try:
        return band_transfer(t, x, y, bands, *segment)
    except AnalysisError:
        return ()
