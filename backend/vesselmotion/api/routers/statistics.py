"""Statistics and spectra of motions (viewers):

- ``GET /api/v1/sources/{id}/statistics``, ``GET /api/v1/berths/{id}/statistics``
- ``GET /api/v1/sources/{id}/spectrum``
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from sqlalchemy.orm import Session

from ...db.models import Source
from ...db.repositories import vessels as vessel_repo
from ...motion.series import DOF_UNITS
from ..access import ViewerDep
from ..deps import SessionDep
from ..motion_statistics import Columns, load_columns, spectra, window_statistics
from ..schemas.common import API_PREFIX, Id
from ..schemas.motions import (BerthStatisticsOut, RangeDep, RangeParams, SpectrumOut,
                               StatisticsOut)
from .berths import found_berth
from .motions import berth_sources
from .sources import found_source

__all__ = ["router"]

router = APIRouter(prefix=API_PREFIX, tags=["statistics"])

_WINDOW = Query(gt=0, allow_inf_nan=False, description=(
    "Window length, seconds (prototype seconds when scale=prototype): consecutive windows "
    "from t0_s. Omitted: one window over the whole range."))
_SEGMENT = Query(gt=0, allow_inf_nan=False, description=(
    "Welch segment length, seconds; default 600 s at prototype scale (600/sqrt(N) s at model "
    "scale), shortened to the longest run without a long gap."))

_STATISTICS = """Per window and per motion, over the measured samples ``x_i`` of the window
(frames without a measurement are left out; surge, sway, heave in m, roll, pitch, yaw in
deg, at the asked scale):

- ``max``, ``min``, ``mean``; ``peak_to_peak`` = max - min;
- ``zero_to_peak`` = max |x_i - mean|: the largest excursion from the mean line;
- ``rms`` = sqrt(mean((x_i - mean)²)): the root mean square about the mean, i.e. sqrt(m0)
  (the motions' zero is the pose at an arbitrary reference instant, so the mean, not 0, is
  the zero line);
- ``significant_amplitude`` = 2 sqrt(m0), with m0 = the variance of the window, which by
  Parseval equals the area under its one-sided variance spectrum (half the significant
  height H_m0 = 4 sqrt(m0); for a sine of amplitude A: sqrt(2) A). The spectrum itself and
  its own 2 sqrt(m0) are ``/sources/{id}/spectrum``.

A window without a measured sample has nulls (never 0). The figures are
``vesselmotion.analysis.statistics``, the functions the alarms use."""

_SPECTRUM = """One-sided Welch variance density spectrum of each asked motion over the
range: the record is put on a regular grid at its median step (gaps of up to 2.5 steps
bridged linearly, longer ones split it into runs); each run is cut into Hann-windowed
segments with 50 % overlap, each segment's mean removed, and the periodograms averaged
over all segments of all runs. ``psd`` in m²/Hz or deg²/Hz; ``m0`` = sum(psd) * df (about
the variance), ``significant_amplitude`` = 2 sqrt(m0); ``bands``: very-low (T >= 300 s),
long-wave (30-300 s) and wind-wave (T < 30 s) periods at prototype scale (divided by
sqrt(N) for a model). 422 when no run is long enough."""


def _columns(session: Session, source: Source, r: RangeParams) -> Columns:
    vessel = vessel_repo.get_vessel(session, source.vessel_id)
    return load_columns(session, source, vessel.scale if vessel else 1.0, (r.t0_s, r.t1_s),
                        r.dofs, r.prototype)


def _statistics_body(session: Session, source: Source, r: RangeParams,
                     window_s: float | None) -> dict:
    cols = _columns(session, source, r)
    return {"source_id": source.id, "scale": cols.scaling.label, "window_s": window_s,
            "units": {d: DOF_UNITS[d] for d in r.dofs},
            "windows": window_statistics(cols, window_s)}


@router.get("/sources/{source_id}/statistics", response_model=StatisticsOut,
            description=_STATISTICS, responses={404: {"description": "No such source"}})
def source_statistics(source_id: Id, session: SessionDep, principal: ViewerDep, r: RangeDep,
                      window_s: Annotated[float | None, _WINDOW] = None) -> StatisticsOut:
    """Statistics of a source's motions per window."""
    source = found_source(session, source_id)
    return StatisticsOut(**_statistics_body(session, source, r, window_s))


@router.get("/berths/{berth_id}/statistics", response_model=BerthStatisticsOut,
            description=_STATISTICS + "\n\nOne entry per source of the berth with samples in "
                                      "the range (newest first, at most max_sources).",
            responses={404: {"description": "No such berth"}})
def berth_statistics(berth_id: Id, session: SessionDep, principal: ViewerDep, r: RangeDep,
                     window_s: Annotated[float | None, _WINDOW] = None,
                     max_sources: Annotated[int, Query(ge=1, le=100)] = 20
                     ) -> BerthStatisticsOut:
    """Statistics of each of a berth's sources."""
    found_berth(session, berth_id)
    bodies = []
    for source in berth_sources(session, berth_id, None, max_sources):
        body = _statistics_body(session, source, r, window_s)
        if any(w["n_samples"] for w in body["windows"]):
            bodies.append(StatisticsOut(**body))
    return BerthStatisticsOut(berth_id=berth_id, sources=bodies)


@router.get("/sources/{source_id}/spectrum", response_model=SpectrumOut, description=_SPECTRUM,
            responses={404: {"description": "No such source"},
                       422: {"description": "Too few measured samples for a spectrum"}})
def source_spectrum(source_id: Id, session: SessionDep, principal: ViewerDep, r: RangeDep,
                    segment_s: Annotated[float | None, _SEGMENT] = None) -> SpectrumOut:
    """Welch spectra of a source's motions."""
    source = found_source(session, source_id)
    cols = _columns(session, source, r)
    return SpectrumOut(source_id=source.id, scale=cols.scaling.label, t0_s=cols.t0_s,
                       t1_s=cols.t1_s, dofs=spectra(cols, segment_s))
