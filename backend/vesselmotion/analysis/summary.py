"""Statistics and spectra of a motions record, per DOF: what ``vesselmotion stats`` prints.

One entry per DOF (:class:`MotionSummary`), every figure from the project's single
implementations:

- ``max``, ``min``, ``mean`` of the measured samples; ``peak_to_peak``, ``zero_to_peak``,
  ``rms`` (about the mean) and ``significant_amplitude`` (``2 sqrt(m0)``, m0 = variance)
  from :mod:`.statistics`;
- ``spectral_significant_amplitude`` = ``2 sqrt(m0)`` with m0 the area under the Welch
  spectrum (:mod:`.spectra`); it matches the time-domain one up to the Welch estimate's
  bias and the gaps left out;
- ``zero_crossing``: H1/3, H_max, T_z and ``H1/3 / 2`` (:mod:`.zero_crossing`);
- ``bands``: m0, ``2 sqrt(m0)`` and peak period of the very-low, long-wave (30-300 s
  prototype) and wind-wave bands, at the record's scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..motion.series import DOF_UNITS, DOFS, MotionSeries
from . import statistics as st
from .errors import AnalysisError
from .spectra import BandStats, Spectrum, band_energy, band_statistics, welch_spectrum
from .zero_crossing import ZeroCrossingStats, zero_crossing_statistics

__all__ = ["MotionSummary", "summarise_dof", "summarise"]


@dataclass(frozen=True)
class MotionSummary:
    """One DOF's statistics (module docstring); values in ``unit`` (m or deg)."""

    dof: str
    unit: str
    n: int
    mean: float
    max: float
    min: float
    peak_to_peak: float
    zero_to_peak: float
    rms: float
    significant_amplitude: float
    spectral_significant_amplitude: float
    zero_crossing: ZeroCrossingStats
    bands: tuple[BandStats, ...] = ()
    spectrum: Spectrum | None = field(default=None, compare=False)

    def to_dict(self) -> dict:
        num = lambda v: float(v) if math.isfinite(v) else None  # noqa: E731
        return {"dof": self.dof, "unit": self.unit, "n": self.n, "mean": num(self.mean), "max": num(self.max),
                "min": num(self.min), "peak_to_peak": num(self.peak_to_peak), "zero_to_peak": num(self.zero_to_peak),
                "rms": num(self.rms), "significant_amplitude": num(self.significant_amplitude),
                "spectral_significant_amplitude": num(self.spectral_significant_amplitude),
                "zero_crossing": self.zero_crossing.to_dict(), "bands": [b.to_dict() for b in self.bands]}


def summarise_dof(t_s, x, dof: str, scale: float = 1.0, segment_s: float | None = None) -> MotionSummary:
    """Statistics of one motion (module docstring).

    Parameters
    ----------
    t_s, x : array_like (N,)
        Times (s) and values (m or deg), NaN where not measured.
    dof : str
        Its name (for the unit).
    scale : float
        N of a 1:N model (1 at full or prototype scale): places the bands.
    segment_s : float, optional
        Welch segment, s (default: :func:`~vesselmotion.analysis.spectra.welch_spectrum`'s).
    """
    v = np.asarray(x, dtype=float)
    finite = v[np.isfinite(v)]
    n = int(finite.size)
    spectrum, bands, spectral = None, (), math.nan
    try:
        spectrum = welch_spectrum(t_s, v, segment_s, scale)
        bands = tuple(band_statistics(spectrum, scale))
        spectral = float(st.significant_amplitude_from_m0(band_energy(spectrum)))
    except AnalysisError:
        pass  # too short or too gappy for a spectrum: the time-domain figures still hold
    return MotionSummary(
        dof, DOF_UNITS[dof], n, float(finite.mean()) if n else math.nan,
        float(finite.max()) if n else math.nan, float(finite.min()) if n else math.nan,
        st.peak_to_peak(v), st.zero_to_peak(v), st.rms(v), st.significant_amplitude(v), spectral,
        zero_crossing_statistics(t_s, v), bands, spectrum)


def summarise(series: MotionSeries, scale: float = 1.0, segment_s: float | None = None) -> dict[str, MotionSummary]:
    """:func:`summarise_dof` of each DOF of a record, over its measured frames."""
    ok = series.ok
    values = np.where(ok[:, None], series.motions, np.nan)
    return {d: summarise_dof(series.t_s, values[:, k], d, scale, segment_s) for k, d in enumerate(DOFS)}
