"""Motion queries: ``GET /api/v1/sources/{id}/motions`` and ``/api/v1/berths/{id}/motions``.

Viewers may read them. See ``api.motion_queries`` for where the samples come from; the
raw exports are in ``exports.py``, statistics and spectra in ``statistics.py``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session

from ...db.models import SOURCE_KINDS, Source
from ...db.repositories import sources as source_repo
from ...db.repositories import vessels as vessel_repo
from ...motion.series import DOF_UNITS
from ..access import ViewerDep
from ..deps import SessionDep
from ..motion_queries import MotionAnswer, MotionQuery, query_motions
from ..schemas.common import API_PREFIX, Id
from ..schemas.motions import (MAX_GAPS_LISTED, BerthMotionsOut, MotionsOut, RangeDep,
                               RangeParams)
from .berths import found_berth
from .sources import found_source

__all__ = ["router", "answer_body", "berth_sources"]

router = APIRouter(prefix=API_PREFIX, tags=["motions"])

_POINTS = Query(ge=4, le=100_000, description=(
    "Most samples per motion (e.g. 2000 for a plot): each of points/4 equal-time buckets "
    "keeps its minimum and maximum, the first and last samples are kept, MinMaxLTTB "
    "chooses the rest. Omitted: every sample (at most 200,000 rows)."))
_MAX_SOURCES = Query(ge=1, le=100, description="Most sources answered (newest first).")
_KIND = Query(pattern=f"^({'|'.join(SOURCE_KINDS)})$", description="Only recordings or streams.")
_DESCRIPTION = """Motions of {what} over ``[t0_s, t1_s)``, per motion as ``t`` and
``values`` arrays (surge, sway, heave in m; roll, pitch, yaw in deg) with ``null`` in both
wherever the record has a gap, so that a plot never joins a line across one. A gap is a
run of rows without a measurement (``lost``, ``no_signal``, ``decode_error``...) or a step
longer than 3 sample periods; ``gaps`` lists them. With ``points``, the series are
downsampled (see the parameter) and the extremes of every bucket are exact; a long range
is read from the stored min/max pyramid (``resolution``)."""


def answer_body(answer: MotionAnswer, points: int | None) -> dict:
    """The MotionsOut body of an answer (plain lists: a raw answer may be large)."""
    series = {}
    for dof, found in answer.series.items():
        t, v = found.as_lists()
        series[dof] = {"unit": DOF_UNITS[dof], "t": t, "values": v}
    gaps = [{"t0_s": a, "t1_s": b} for a, b in zip(answer.gaps.start_s[:MAX_GAPS_LISTED].tolist(),
                                                    answer.gaps.end_s[:MAX_GAPS_LISTED].tolist())]
    return {"source_id": answer.source_id, "scale": answer.scale, "t0_s": answer.t0_s,
            "t1_s": answer.t1_s, "resolution": answer.resolution, "points": points,
            "n_samples": answer.n_samples, "series": series, "gaps": gaps,
            "gaps_total": len(answer.gaps), "gaps_exact": answer.gaps_exact}


def _answer(session: Session, source: Source, r: RangeParams, points: int | None) -> MotionAnswer:
    vessel = vessel_repo.get_vessel(session, source.vessel_id)
    query = MotionQuery(r.t0_s, r.t1_s, r.dofs, points, r.prototype)
    return query_motions(session, source, vessel.scale if vessel else 1.0, query)


@router.get("/sources/{source_id}/motions", response_model=MotionsOut,
            description=_DESCRIPTION.format(what="one source"),
            responses={404: {"description": "No such source"},
                       422: {"description": "Invalid parameters, or too many rows without "
                                            "points"}})
def source_motions(source_id: Id, session: SessionDep, principal: ViewerDep, r: RangeDep,
                   points: Annotated[int | None, _POINTS] = None) -> JSONResponse:
    """A source's motions."""
    source = found_source(session, source_id)
    return JSONResponse(answer_body(_answer(session, source, r, points), points))


def berth_sources(session: Session, berth_id: int, kind: str | None, limit: int) -> list[Source]:
    """The berth's sources (newest first, at most ``limit``, of ``kind`` when given)."""
    where = source_repo.SourceFilter(berth_id=berth_id, kind=kind)
    return source_repo.page_sources(session, where, "created_at", True, limit, 0).items


@router.get("/berths/{berth_id}/motions", response_model=BerthMotionsOut,
            description=_DESCRIPTION.format(what="each of a berth's sources that has samples "
                                                 "in the range"),
            responses={404: {"description": "No such berth"}})
def berth_motions(berth_id: Id, session: SessionDep, principal: ViewerDep, r: RangeDep,
                  points: Annotated[int | None, _POINTS] = None,
                  kind: Annotated[str | None, _KIND] = None,
                  max_sources: Annotated[int, _MAX_SOURCES] = 20) -> JSONResponse:
    """The motions of a berth's sources."""
    found_berth(session, berth_id)
    bodies = []
    for source in berth_sources(session, berth_id, kind, max_sources):
        answer = _answer(session, source, r, points)
        if answer.n_samples:
            bodies.append(answer_body(answer, points))
    return JSONResponse({"berth_id": berth_id, "sources": bodies})
