"""Query parameters and bodies of the motion, statistics and spectrum endpoints."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from fastapi import Depends, Query
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ConfigDict

from ...motion.series import DOFS

__all__ = ["Dof", "Scale", "RangeParams", "RangeDep", "range_params", "DofSeriesOut", "GapOut",
           "MotionsOut",
           "BerthMotionsOut", "DofStatsOut", "WindowOut", "StatisticsOut",
           "BerthStatisticsOut", "BandOut", "DofSpectrumOut", "SpectrumOut", "MAX_GAPS_LISTED"]

Dof = Literal["surge", "sway", "heave", "roll", "pitch", "yaw"]
Scale = Literal["model", "prototype"]
#: Most gaps listed in an answer (``gaps_total`` counts them all).
MAX_GAPS_LISTED = 10_000

_T0 = Query(allow_inf_nan=False, description=(
    "Start (inclusive), seconds on the source's clock: from the start of the file for a "
    "recording, Unix time for a stream; prototype seconds when scale=prototype. "
    "Default: the first sample."))
_T1 = Query(allow_inf_nan=False, description="End (exclusive), as t0_s. Default: after the "
                                              "last sample.")
_DOFS = Query(description="Motions to return (repeat the parameter); default: all six.")
_SCALE = Query(description=(
    "model: as measured; prototype: Froude-scaled with the vessel's scale N (lengths x N, "
    "times x sqrt(N) about the start of the file for a recording, about the first sample "
    "for a stream; angles unchanged)."))


@dataclass(frozen=True)
class RangeParams:
    """Time range, motions and scale of a query (shared by every motions endpoint)."""

    t0_s: float | None
    t1_s: float | None
    dofs: tuple[str, ...]
    scale: str

    @property
    def prototype(self) -> bool:
        return self.scale == "prototype"


def range_params(t0_s: Annotated[float | None, _T0] = None,
                 t1_s: Annotated[float | None, _T1] = None,
                 dofs: Annotated[list[Dof] | None, _DOFS] = None,
                 scale: Annotated[Scale, _SCALE] = "model") -> RangeParams:
    """The query's range; 422 when t1_s is not after t0_s. Motions each once, DOFS order."""
    if t0_s is not None and t1_s is not None and not t1_s > t0_s:
        raise RequestValidationError([{"type": "value_error", "loc": ("query", "t1_s"),
                                       "msg": f"t1_s must be after t0_s ({t0_s})",
                                       "input": t1_s}])
    asked = set(dofs or DOFS)
    return RangeParams(t0_s, t1_s, tuple(d for d in DOFS if d in asked), scale)


RangeDep = Annotated[RangeParams, Depends(range_params)]


class DofSeriesOut(BaseModel):
    """One motion: times (s) and values (``unit``), with ``null`` in both at every gap."""

    unit: str
    t: list[float | None]
    values: list[float | None]


class GapOut(BaseModel):
    """A time without measurement: from the last measured sample before it to the first
    after it (or to the first/last row at the edges of the range), seconds."""

    t0_s: float
    t1_s: float


_MOTIONS_EXAMPLE = {
    "source_id": 12, "scale": "model", "t0_s": 0.0, "t1_s": 86400.0,
    "resolution": "blocks of 10 s", "points": 2000, "n_samples": 2160000,
    "series": {"heave": {"unit": "m", "t": [0.0, 0.04, None, 612.4, 612.44],
                         "values": [0.0012, 0.0013, None, -0.0101, -0.0099]}},
    "gaps": [{"t0_s": 0.04, "t1_s": 612.4}], "gaps_total": 1, "gaps_exact": True}


class MotionsOut(BaseModel):
    """Motions of one source over a range.

    ``resolution`` "raw" (the stored samples) or "blocks of L s" (read from the min/max
    pyramid: each bucket's extremes are still exact); ``points`` the most samples per motion
    that were asked for (null: all); ``n_samples`` rows in the range; ``gaps`` the times
    without measurement (the first MAX_GAPS_LISTED; ``gaps_total`` counts all), exact
    unless ``gaps_exact`` is false (then a gap inside a pyramid block is shown as the span
    of that block's gaps).
    """

    model_config = ConfigDict(json_schema_extra={"examples": [_MOTIONS_EXAMPLE]})
    source_id: int
    scale: str
    t0_s: float | None
    t1_s: float | None
    resolution: str
    points: int | None
    n_samples: int
    series: dict[str, DofSeriesOut]
    gaps: list[GapOut]
    gaps_total: int
    gaps_exact: bool


class BerthMotionsOut(BaseModel):
    """Motions of each of a berth's sources with samples in the range (newest first)."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"berth_id": 1, "sources": [_MOTIONS_EXAMPLE]}]})
    berth_id: int
    sources: list[MotionsOut]


class DofStatsOut(BaseModel):
    """Statistics of one motion in one window (unit of the motion; null without samples)."""

    n_valid: int
    mean: float | None
    max: float | None
    min: float | None
    peak_to_peak: float | None
    zero_to_peak: float | None
    rms: float | None
    significant_amplitude: float | None


class WindowOut(BaseModel):
    """One window ``[t0_s, t1_s)`` and its rows."""

    t0_s: float
    t1_s: float
    n_samples: int
    dofs: dict[str, DofStatsOut]


class StatisticsOut(BaseModel):
    """Statistics per window and per motion (definitions in the endpoint description)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "source_id": 12, "scale": "prototype (1:100 Froude)", "window_s": 600.0,
        "units": {"heave": "m"}, "windows": [{"t0_s": 0.0, "t1_s": 600.0, "n_samples": 1500,
            "dofs": {"heave": {"n_valid": 1498, "mean": 0.001, "max": 0.21, "min": -0.19,
                               "peak_to_peak": 0.40, "zero_to_peak": 0.209, "rms": 0.141,
                               "significant_amplitude": 0.282}}}]}]})
    source_id: int
    scale: str
    window_s: float | None
    units: dict[str, str]
    windows: list[WindowOut]


class BerthStatisticsOut(BaseModel):
    """Statistics of each of a berth's sources with samples in the range."""

    berth_id: int
    sources: list[StatisticsOut]


class BandOut(BaseModel):
    """A frequency band ``[f_lo_hz, f_hi_hz)`` (null: up to Nyquist): its m0 (unit²),
    ``2 sqrt(m0)`` and the period of its highest bin (s)."""

    name: str
    f_lo_hz: float
    f_hi_hz: float | None
    m0: float
    significant_amplitude: float
    peak_period_s: float | None


class DofSpectrumOut(BaseModel):
    """A one-sided Welch variance density spectrum: ``psd`` in ``unit`` (m²/Hz or deg²/Hz)
    at ``f_hz``; ``m0`` = its area (unit²), ``significant_amplitude`` = 2 sqrt(m0)."""

    unit: str
    f_hz: list[float]
    psd: list[float]
    df_hz: float
    dt_s: float
    segment_samples: int
    n_segments: int
    m0: float
    significant_amplitude: float
    peak_period_s: float | None
    bands: list[BandOut]


class SpectrumOut(BaseModel):
    """Spectra of the asked motions over one range."""

    source_id: int
    scale: str
    t0_s: float | None
    t1_s: float | None
    dofs: dict[str, DofSpectrumOut]
