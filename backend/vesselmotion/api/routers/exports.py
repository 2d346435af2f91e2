"""Raw motion exports of a source (viewers): every stored row, one per frame.

- ``GET /api/v1/sources/{id}/motions.csv``: the motions file of formats.md (the
  ``formats.motions`` writer): ``# key: value`` comments (source id and name; the scale when
  prototype), the header, then the rows; frames without a measurement have empty motion
  fields. Streamed a page of rows at a time (:data:`EXPORT_PAGE_ROWS`).
- ``GET /api/v1/sources/{id}/motions.parquet``: the same columns (``t`` s, ``frame``,
  surge/sway/heave m, roll/pitch/yaw deg, ``rms_px`` px, ``n_points``, ``status``; null where
  not measured), one row group per page, streamed; the metadata (source, scale, units) is
  in the file's key-value metadata.
- ``GET /api/v1/sources/{id}/motions.json``: the JSON motions file (columns as arrays), built
  whole, so limited to :data:`MAX_JSON_ROWS` rows (422 beyond: use CSV or Parquet).

``t0_s``, ``t1_s`` and ``scale`` as for the motion queries.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import JSONResponse, StreamingResponse
from sqlalchemy.orm import Session, sessionmaker

from ...db.repositories import vessels as vessel_repo
from ...db.repositories.samples import count_samples, samples_page
from ...db.session import session_scope
from ...formats.motions import motions_to_csv_lines, motions_to_dict
from ...motion.froude import to_prototype
from ...motion.series import DOF_UNITS, DOFS, MotionSeries
from ..access import ViewerDep
from ..deps import SessionDep
from ..motion_queries import Scaling, resolved_range, scaling_of
from ..schemas.common import API_PREFIX, Id
from ..schemas.motions import RangeDep
from .sources import found_source

__all__ = ["router", "EXPORT_PAGE_ROWS", "MAX_JSON_ROWS"]

router = APIRouter(prefix=f"{API_PREFIX}/sources/{{source_id}}", tags=["motions"])

#: Rows read per query while streaming an export.
EXPORT_PAGE_ROWS = 20_000
#: Most rows of a JSON export.
MAX_JSON_ROWS = 500_000
_NOT_FOUND = {404: {"description": "No such source"}}


@dataclass(frozen=True)
class _Export:
    source_id: int
    window: tuple[float, float] | None  # stored clock; None: no samples in range
    scaling: Scaling
    meta: dict


def _export(session: Session, source_id: int, r) -> _Export:  # noqa: ANN001 - RangeParams
    source = found_source(session, source_id)
    vessel = vessel_repo.get_vessel(session, source.vessel_id)
    scaling = scaling_of(session, source, vessel.scale if vessel else 1.0, r.prototype)
    window = resolved_range(session, source_id, r.t0_s, r.t1_s, scaling)
    meta = {"source_id": source_id, "source": source.name or f"source {source_id}"}
    return _Export(source_id, window, scaling, meta)


def _scaled(series: MotionSeries, e: _Export) -> MotionSeries:
    if not e.scaling.prototype:
        return series
    return to_prototype(series, e.scaling.scale, e.scaling.t_origin_s)


def _pages(sessions: sessionmaker[Session], e: _Export) -> Iterator[MotionSeries]:
    """The export's rows a page at a time (each page in its own short transaction)."""
    if e.window is None:
        return
    after = None
    while True:
        with session_scope(sessions) as session:
            page = samples_page(session, e.source_id, after, e.window[0], e.window[1],
                                EXPORT_PAGE_ROWS)
        if len(page) == 0:
            return
        yield _scaled(page, e)
        if len(page) < EXPORT_PAGE_ROWS:
            return
        # Keyset on the stored clock (the page before scaling).
        after = (float(page.t_s[-1]), int(page.frame[-1]))


def _empty(e: _Export) -> MotionSeries:
    series = MotionSeries(np.empty(0), np.empty(0, np.int64), np.empty((0, 6)), np.empty(0),
                          np.empty(0, np.int64), (), {})
    return _scaled(series, e)


def _csv(sessions: sessionmaker[Session], e: _Export) -> Iterator[str]:
    first = True
    for page in _pages(sessions, e):
        if first:
            yield from motions_to_csv_lines(replace(page, meta={**e.meta, **page.meta}))
            first = False
            continue
        rows = motions_to_csv_lines(replace(page, meta={}))
        next(rows)  # the header, written once with the first page
        yield from rows
    if first:
        empty = _empty(e)
        yield from motions_to_csv_lines(replace(empty, meta={**e.meta, **empty.meta}))


def _attachment(e: _Export, suffix: str) -> dict[str, str]:
    return {"Content-Disposition":
            f'attachment; filename="source-{e.source_id}-motions.{suffix}"'}


@router.get("/motions.csv", response_class=StreamingResponse, responses={
    **_NOT_FOUND, 200: {"content": {"text/csv": {"example": (
        "# source_id: 12\n# source: run 3\nt,frame,surge,sway,heave,roll,pitch,yaw,rms_px,"
        "n_points,status\n0.0,0,0.0,0.0,0.0,0.0,0.0,0.0,0.08,14,ok\n0.04,1,,,,,,,,0,lost\n")}}}})
def motions_csv(source_id: Id, request: Request, session: SessionDep, principal: ViewerDep,
                r: RangeDep) -> StreamingResponse:
    """The motions file (CSV) of a source, streamed."""
    e = _export(session, source_id, r)
    return StreamingResponse(_csv(request.app.state.sessions, e), media_type="text/csv",
                             headers=_attachment(e, "csv"))


def _arrow_schema(e: _Export) -> pa.Schema:
    meta = {**e.meta, "scale": e.scaling.label,
            "units": {"t": "s", **DOF_UNITS, "rms_px": "px"}}
    fields = [pa.field("t", pa.float64()), pa.field("frame", pa.int64())]
    fields += [pa.field(d, pa.float64()) for d in DOFS]
    fields += [pa.field("rms_px", pa.float64()), pa.field("n_points", pa.int32()),
               pa.field("status", pa.string())]
    return pa.schema(fields, metadata={k: json.dumps(v) if not isinstance(v, str) else v
                                       for k, v in meta.items()})


def _table(page: MotionSeries, schema: pa.Schema) -> pa.Table:
    ok = page.ok
    columns = [pa.array(page.t_s), pa.array(page.frame)]
    for j in range(6):
        values = page.motions[:, j]
        columns.append(pa.array(values, mask=~(ok & np.isfinite(values))))
    columns += [pa.array(page.rms_px, mask=~(ok & np.isfinite(page.rms_px))),
                pa.array(page.n_points.astype(np.int32)), pa.array(list(page.status),
                                                                   type=pa.string())]
    return pa.Table.from_arrays(columns, schema=schema)


class _Sink:
    """A write-only file for pyarrow whose bytes are taken out as the file grows."""

    closed = False

    def __init__(self) -> None:
        self._chunks: list[bytes] = []
        self._position = 0

    def write(self, data: bytes) -> int:
        chunk = bytes(data)
        self._chunks.append(chunk)
        self._position += len(chunk)
        return len(chunk)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        return None

    def close(self) -> None:
        self.closed = True

    def take(self) -> bytes:
        out, self._chunks = b"".join(self._chunks), []
        return out


def _parquet(sessions: sessionmaker[Session], e: _Export) -> Iterator[bytes]:
    schema = _arrow_schema(e)
    sink = _Sink()
    writer = pq.ParquetWriter(pa.PythonFile(sink, mode="w"), schema)
    try:
        for page in _pages(sessions, e):
            writer.write_table(_table(page, schema))
            yield sink.take()
    finally:
        writer.close()
    yield sink.take()


@router.get("/motions.parquet", response_class=StreamingResponse, responses={
    **_NOT_FOUND, 200: {"content": {"application/vnd.apache.parquet": {}}}})
def motions_parquet(source_id: Id, request: Request, session: SessionDep,
                    principal: ViewerDep, r: RangeDep) -> StreamingResponse:
    """The motions of a source as Parquet, streamed a row group at a time."""
    e = _export(session, source_id, r)
    return StreamingResponse(_parquet(request.app.state.sessions, e),
                             media_type="application/vnd.apache.parquet",
                             headers=_attachment(e, "parquet"))


@router.get("/motions.json", responses={
    **_NOT_FOUND, 422: {"description": f"More than {MAX_JSON_ROWS} rows"},
    200: {"content": {"application/json": {"example": {
        "meta": {"source_id": 12, "source": "run 3"}, "t": [0.0, 0.04], "frame": [0, 1],
        "surge": [0.0, None], "sway": [0.0, None], "heave": [0.0, None], "roll": [0.0, None],
        "pitch": [0.0, None], "yaw": [0.0, None], "rms_px": [0.08, None], "n_points": [14, 0],
        "status": ["ok", "lost"]}}}}})
def motions_json(source_id: Id, request: Request, session: SessionDep, principal: ViewerDep,
                 r: RangeDep) -> JSONResponse:
    """The motions file (JSON form) of a source."""
    e = _export(session, source_id, r)
    if e.window is not None:
        n = count_samples(session, source_id, *e.window)
        if n > MAX_JSON_ROWS:
            raise HTTPException(422, f"the range holds {n} rows, more than {MAX_JSON_ROWS} for "
                                     "JSON: narrow t0_s/t1_s or download motions.csv or "
                                     "motions.parquet")
    pages = list(_pages(request.app.state.sessions, e)) or [_empty(e)]
    whole = MotionSeries(*(np.concatenate([getattr(p, f) for p in pages]) for f in
                           ("t_s", "frame", "motions", "rms_px", "n_points")),
                         tuple(s for p in pages for s in p.status), pages[0].meta)
    return JSONResponse(motions_to_dict(whole, e.meta))
