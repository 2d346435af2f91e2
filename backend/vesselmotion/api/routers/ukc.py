"""A berth's under-keel clearance: its stored inputs and the UKC of its latest motions.

- ``GET /api/v1/berths/{id}/ukc/settings`` (viewer): the inputs (404 until stored).
- ``PUT /api/v1/berths/{id}/ukc/settings`` (operator): JSON of :class:`UkcSettings`; the
  tide is either ``tide_m`` (constant, m above chart datum) or ``tide_levels``
  (``{"t": [...], "level": [...]}``, seconds on the motions' clock: UNIX seconds for live
  streams). Checked as analysis/ukc.py checks them (422 with the reason).
- ``GET /api/v1/berths/{id}/ukc?source_id=&window_s=600`` (viewer): the UKC over the last
  ``window_s`` seconds of the source's samples (default: the berth's newest source), as
  ``ukc_to_dict`` (least UKC, where and when, largest sinkage, time below the threshold)
  plus ``latest``: the last measured sample's UKC, corner and whether it is below the
  threshold, and ``configured: true``. A berth without UKC inputs answers 200 with
  ``configured: false`` and the reason (a state a live display polls, not a missing
  resource). Poll it for a live value (the dashboard's live page does).

  ``alarm``: the berth's live UKC alarm (``criteria.ukc``; judged by the live streams when
  a ``threshold_m`` is set): ``judged`` (false without a threshold, with ``detail``),
  ``state`` (no_data / normal / warning / alarm; ``no_data`` until a live stream measured
  it), ``since`` (ISO 8601 UTC of the transition into it, null before any), ``since_t_s``
  (the same on the source's clock), ``event_id`` (the alarm event, for acknowledging it at
  ``POST /api/v1/alarms/events/{id}/ack``), ``acknowledged``, ``alarm_below_m`` and
  ``warning_below_m`` (the levels at the motions' scale, comparable with ``latest.ukc_m``:
  the threshold, and the threshold plus the berth's ``ukc_warning_margin_m`` / N),
  ``scale`` (N of the source's 1:N vessel), and ``value_prototype_m`` /
  ``threshold_prototype_m`` (the least UKC over the alarm window and the level it was
  compared with at that transition, prototype m; null for no_data).
"""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, ConfigDict, Field

from ...analysis.errors import AnalysisError
from ...analysis.report_json import clean, ukc_to_dict
from ...analysis.ukc import CORNER_NAMES, HullGeometry, UkcInputs, UkcResult, tide_at, ukc
from ...criteria import UKC_CHANNEL
from ...db.repositories import alarms as alarm_repo
from ...db.repositories import berths
from ...db.repositories import ukc as ukc_repo
from ...db.repositories import vessels as vessel_repo
from ...db.repositories.samples import samples_in_range, time_span
from ...db.repositories.sources import get_source
from ...workers import alarm_store
from ..access import OperatorDep, ViewerDep
from ..deps import SessionDep
from ..job_schemas import API_PREFIX

__all__ = ["router", "UkcSettings"]

router = APIRouter(prefix=API_PREFIX, tags=["ukc"])


class TideLevels(BaseModel):
    model_config = ConfigDict(extra="forbid")
    t: list[float] = Field(min_length=1, description="s, on the motions' clock")
    level: list[float] = Field(min_length=1, description="m above chart datum")


class UkcSettings(BaseModel):
    """A berth's UKC inputs, metres (analysis/ukc.py)."""

    model_config = ConfigDict(extra="forbid")
    depth_to_chart_datum_m: float
    static_draft_m: float
    length_m: float
    beam_m: float
    kg_m: float | None = None
    lcg_m: float = 0.0
    bilge_radius_m: float = 0.0
    tide_m: float | None = None
    tide_levels: TideLevels | None = None
    threshold_m: float | None = Field(default=None, gt=0, description="least acceptable UKC, m; "
                                      "set: the berth's streams raise a UKC alarm below it")

    def inputs(self) -> UkcInputs:
        """The analysis inputs; AnalysisError when a value is out of range."""
        return UkcInputs(self.depth_to_chart_datum_m, self.static_draft_m,
                         HullGeometry(self.length_m, self.beam_m, self.kg_m, self.lcg_m, self.bilge_radius_m))

    def tide_at(self, t_s: np.ndarray) -> np.ndarray:
        if self.tide_levels is None:
            return np.full(np.shape(t_s), float(self.tide_m))
        return tide_at(t_s, self.tide_levels.t, self.tide_levels.level)


def _berth_or_404(session, berth_id: int) -> None:  # noqa: ANN001
    if berths.get_berth(session, berth_id) is None:
        raise HTTPException(404, f"berth {berth_id} does not exist")


def _checked(settings: UkcSettings) -> None:
    if (settings.tide_m is None) == (settings.tide_levels is None):
        raise HTTPException(422, "give the tide as tide_m (a constant level) or as tide_levels (one of them)")
    try:
        settings.inputs()
        if settings.tide_levels is not None:
            settings.tide_at(np.array([settings.tide_levels.t[0]]))
    except AnalysisError as err:
        raise HTTPException(422, str(err)) from None


@router.get("/berths/{berth_id}/ukc/settings", response_model=UkcSettings)
def get_settings(berth_id: int, principal: ViewerDep, session: SessionDep) -> UkcSettings:
    """The berth's stored UKC inputs."""
    _berth_or_404(session, berth_id)
    row = ukc_repo.get_ukc_settings(session, berth_id)
    if row is None:
        raise HTTPException(404, f"berth {berth_id} has no UKC settings: PUT them first")
    return UkcSettings.model_validate({name: getattr(row, name) for name in ukc_repo.UKC_FIELDS})


@router.put("/berths/{berth_id}/ukc/settings", response_model=UkcSettings)
def put_settings(berth_id: int, settings: UkcSettings, principal: OperatorDep, session: SessionDep) -> UkcSettings:
    """Store (replace) the berth's UKC inputs."""
    _berth_or_404(session, berth_id)
    _checked(settings)
    ukc_repo.put_ukc_settings(session, berth_id, settings.model_dump())
    return settings


def _latest(result: UkcResult, threshold_m: float | None) -> dict | None:
    ok = np.flatnonzero(np.isfinite(result.ukc_m))
    if ok.size == 0:
        return None
    i = int(ok[-1])
    value = float(result.ukc_m[i])
    return {"t_s": float(result.t_s[i]), "ukc_m": value, "sinkage_m": float(result.sinkage_m[i]),
            "tide_m": float(result.tide_m[i]), "corner": CORNER_NAMES[int(result.corner[i])],
            "below_threshold": None if threshold_m is None else value < threshold_m}


def _alarm(session, berth_id: int, settings: UkcSettings, scale: float) -> dict:  # noqa: ANN001
    if settings.threshold_m is None:
        return {"judged": False, "state": None, "since": None,
                "detail": "no threshold_m in the UKC settings: no UKC alarm"}
    setup = alarm_store.berth_setup(session, berth_id)
    margin = setup.settings.ukc_warning_margin_m
    event = alarm_repo.latest_events(session, berth_id, "live", [UKC_CHANNEL]).get(UKC_CHANNEL)
    return {"judged": True, "state": event.to_state if event else "no_data",
            "since": event.at.isoformat() if event else None,
            "since_t_s": event.t_s if event else None,
            "event_id": event.id if event else None,
            "acknowledged": bool(event is not None and event.ack_at is not None),
            "alarm_below_m": settings.threshold_m,
            "warning_below_m": settings.threshold_m + margin / scale, "scale": scale,
            "value_prototype_m": event.value if event else None,
            "threshold_prototype_m": event.threshold if event else None}


@router.get("/berths/{berth_id}/ukc")
def berth_ukc(berth_id: int, principal: ViewerDep, session: SessionDep, source_id: int | None = None,
              window_s: float = Query(600.0, gt=0, le=86400.0)) -> dict:
    """UKC over the last ``window_s`` of a source of the berth (module docstring)."""
    _berth_or_404(session, berth_id)
    if ukc_repo.get_ukc_settings(session, berth_id) is None:
        return {"berth_id": berth_id, "configured": False,
                "detail": f"berth {berth_id} has no UKC settings: PUT /api/v1/berths/{berth_id}/ukc/settings"}
    settings = get_settings(berth_id, principal, session)
    source_id = source_id if source_id is not None else ukc_repo.latest_source_id(session, berth_id)
    source = None if source_id is None else get_source(session, source_id)
    if source is None or source.berth_id != berth_id:
        raise HTTPException(404, f"berth {berth_id} has no source {source_id}" if source_id is not None
                            else f"berth {berth_id} has no source yet")
    span = time_span(session, source_id)
    if span is None:
        raise HTTPException(422, f"source {source_id} has no samples yet")
    series = samples_in_range(session, source_id, span[1] - window_s, None)
    values = np.where(series.ok[:, None], series.motions, np.nan)
    try:
        result = ukc(series.t_s, values, settings.inputs(), settings.tide_at(series.t_s))
    except AnalysisError as err:
        raise HTTPException(422, str(err)) from None
    body = ukc_to_dict(result, settings.threshold_m)
    vessel = vessel_repo.get_vessel(session, source.vessel_id) if source.vessel_id else None
    scale = float(vessel.scale) if vessel is not None else 1.0
    body.update(berth_id=berth_id, configured=True, source_id=source_id, t0_s=float(series.t_s[0]),
                t1_s=float(series.t_s[-1]),
                latest=_latest(result, settings.threshold_m),
                alarm=_alarm(session, berth_id, settings, scale))
    return clean(body)


