"""Motion samples: idempotent batched writes and (source, time-range) reads.

A row is ``(frame, t_s, surge, sway, heave, roll, pitch, yaw, rms_px, n_points, status)``
in the motions file's units (s, m, deg, px). NaN or None motions are stored as NULL.
Writes are idempotent on (source_id, frame): a re-sent batch inserts nothing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from itertools import islice
from typing import Any

import numpy as np
from sqlalchemy import and_, func, or_, select
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from ...motion.series import DOFS, MotionSeries
from ..models import MotionSample, Source
from ._dialect import insert_ignoring_conflicts
from ._numpy import is_postgres
from .sample_blocks import columns_of_rows, lock_source, refresh_blocks, sample_period_s

__all__ = ["SAMPLE_COLUMNS", "insert_samples", "rows_from_series", "samples_in_range",
           "samples_page", "count_samples", "time_span"]

SAMPLE_COLUMNS = ("frame", "t_s", *DOFS, "rms_px", "n_points", "status")
_COPY_TYPES = ["int4", "float8", *["float8"] * 7, "int4", "varchar"]
_TEMP = "_vm_samples_in"
_COLUMNS = ", ".join(SAMPLE_COLUMNS)
_N_COLUMNS = len(SAMPLE_COLUMNS)
BATCH_ROWS = 20_000


def _clean(row: Sequence[Any]) -> tuple[Any, ...]:
    if len(row) != _N_COLUMNS:
        raise ValueError(f"a sample row has {_N_COLUMNS} fields ({_COLUMNS}), got {len(row)}")
    t_s = float(row[1])
    if not math.isfinite(t_s):
        raise ValueError(f"frame {row[0]}: t_s must be finite, got {t_s}")
    # `v != v` is the cheap NaN test; NaN motions are stored as NULL, never as NaN.
    values = [None if v is None or v != v else v for v in row[2:9]]
    return (int(row[0]), t_s, *values, int(row[9]), str(row[10]))


def _batches(rows: Iterable[Sequence[Any]], size: int) -> Iterator[list[tuple[Any, ...]]]:
    cleaned = map(_clean, rows)
    while batch := list(islice(cleaned, size)):
        yield batch


def rows_from_series(series: MotionSeries) -> list[tuple[Any, ...]]:
    """The rows of a MotionSeries, in SAMPLE_COLUMNS order (Python scalars)."""
    return list(zip(series.frame.tolist(), series.t_s.tolist(), *series.motions.T.tolist(),
                    series.rms_px.tolist(), series.n_points.tolist(), series.status))


def insert_samples(session: Session, source_id: int, rows: Iterable[Sequence[Any]]) -> int:
    """Insert samples of one source in batches; rows already stored are skipped.

    Parameters
    ----------
    session : Session
        The caller commits.
    source_id : int
    rows : iterable of sequences
        ``(frame, t_s, surge, sway, heave, roll, pitch, yaw, rms_px, n_points, status)``.

    Returns
    -------
    int
        How many rows were new.
    """
    connection = session.connection()
    # Taken before writing: concurrent writers of one source then refresh its blocks in
    # turn, each seeing the rows of those before it (sample_blocks module docstring).
    lock_source(connection, source_id)
    period_s: float | None = None
    inserted = 0
    copy = is_postgres(connection)
    statement = None if copy else insert_ignoring_conflicts(session, MotionSample.__table__,
                                                            ["source_id", "frame"])
    for batch in _batches(rows, 10 * BATCH_ROWS if copy else BATCH_ROWS):
        if copy:
            new = _copy_batch(connection, source_id, batch)
        else:
            params = [dict(zip(SAMPLE_COLUMNS, row), source_id=source_id) for row in batch]
            new = connection.execute(statement, params).rowcount
        if new:
            if period_s is None:
                period_s = _period_s(connection, source_id)
            # When every row was new the batch is what is stored: no need to read it back.
            written = columns_of_rows(batch)
            refresh_blocks(connection, source_id, float(written.t_s.min()),
                           float(written.t_s.max()), period_s,
                           written if new == len(batch) else None)
        inserted += new
    return inserted


def _period_s(connection: Connection, source_id: int) -> float:
    fps = connection.execute(select(Source.fps).where(Source.id == source_id)).scalar()
    return sample_period_s(connection, source_id, fps)


def _copy_batch(connection: Connection, source_id: int, batch: list[tuple[Any, ...]]) -> int:
    """PostgreSQL: binary COPY, idempotent.

    New rows (the usual case) are copied straight into the table inside a savepoint. If
    any of them exists already (a re-sent batch), the savepoint is rolled back and the
    batch goes through a temp table and ``INSERT ... ON CONFLICT DO NOTHING``, since COPY
    itself cannot skip duplicates. The direct COPY is ≈ 1.7x faster than the detour.
    """
    with connection.connection.driver_connection.cursor() as cursor:
        if _copy_direct(cursor, source_id, batch):
            return len(batch)
        return _copy_via_temp(cursor, source_id, batch)


def _copy_direct(cursor: Any, source_id: int, batch: list[tuple[Any, ...]]) -> bool:
    """COPY into motion_samples; False (and nothing written) if a row existed already."""
    import psycopg  # only the PostgreSQL path needs libpq

    # A plain SAVEPOINT statement, not psycopg's transaction(): on a connection that has
    # not run anything yet, that would open and COMMIT a transaction of its own instead
    # of joining the caller's.
    cursor.execute("SAVEPOINT vm_samples_copy")
    try:
        with cursor.copy(f"COPY motion_samples (source_id, {_COLUMNS}) "
                         "FROM STDIN (FORMAT BINARY)") as copy:
            copy.set_types(["int4", *_COPY_TYPES])
            for row in batch:
                copy.write_row((source_id, *row))
    except psycopg.errors.UniqueViolation:
        cursor.execute("ROLLBACK TO SAVEPOINT vm_samples_copy")
        return False
    cursor.execute("RELEASE SAVEPOINT vm_samples_copy")
    return True


def _copy_via_temp(cursor: Any, source_id: int, batch: list[tuple[Any, ...]]) -> int:
    """COPY into a temp table, then insert the rows not stored yet; how many were new."""
    cursor.execute(
        f"CREATE TEMP TABLE IF NOT EXISTS {_TEMP} (frame int4, t_s float8, surge float8, "
        "sway float8, heave float8, roll float8, pitch float8, yaw float8, rms_px float8, "
        "n_points int4, status varchar(32)) ON COMMIT DELETE ROWS")
    with cursor.copy(f"COPY {_TEMP} ({_COLUMNS}) FROM STDIN (FORMAT BINARY)") as copy:
        copy.set_types(_COPY_TYPES)
        for row in batch:
            copy.write_row(row)
    cursor.execute(
        f"INSERT INTO motion_samples (source_id, {_COLUMNS}) SELECT %s, {_COLUMNS} "
        f"FROM {_TEMP} ON CONFLICT (source_id, frame) DO NOTHING", (source_id,))
    inserted = cursor.rowcount
    cursor.execute(f"DELETE FROM {_TEMP}")
    return inserted


def _sample_query(source_id: int, t0_s: float | None, t1_s: float | None):  # noqa: ANN202
    m = MotionSample
    query = select(m.frame, m.t_s, m.surge, m.sway, m.heave, m.roll, m.pitch, m.yaw,
                   m.rms_px, m.n_points, m.status).where(m.source_id == source_id)
    if t0_s is not None:
        query = query.where(m.t_s >= t0_s)
    if t1_s is not None:
        query = query.where(m.t_s < t1_s)
    return query.order_by(m.t_s, m.frame)


def _series(rows: Sequence[Any], source_id: int) -> MotionSeries:
    meta = {"source_id": source_id}
    if not rows:
        return MotionSeries(np.empty(0), np.empty(0, np.int64), np.empty((0, 6)),
                            np.empty(0), np.empty(0, np.int64), (), meta)
    cols = list(zip(*rows))
    # numpy turns None into NaN when the dtype is float: NULL motions become NaN.
    motions = np.array(cols[2:8], dtype=float).T
    return MotionSeries(np.array(cols[1], dtype=float), np.array(cols[0], dtype=np.int64),
                        motions, np.array(cols[8], dtype=float),
                        np.array(cols[9], dtype=np.int64), cols[10], meta)


def samples_in_range(session: Session, source_id: int, t0_s: float | None = None,
                     t1_s: float | None = None) -> MotionSeries:
    """Samples of a source with ``t0_s <= t < t1_s`` (None: unbounded), ordered by time.

    Returns
    -------
    MotionSeries
        NULL motions come back as NaN; ``meta`` holds ``source_id``.
    """
    # Core execution: plain tuples, without the ORM's per-row bookkeeping (≈ 2x faster).
    rows = session.connection().execute(_sample_query(source_id, t0_s, t1_s)).all()
    return _series(rows, source_id)


def samples_page(session: Session, source_id: int, after: tuple[float, int] | None,
                 t0_s: float | None, t1_s: float | None, limit: int) -> MotionSeries:
    """Up to ``limit`` samples in ``[t0_s, t1_s)`` following ``after`` = (t_s, frame) of the
    previous page's last row (keyset pagination: each page is one index range scan)."""
    query = _sample_query(source_id, t0_s, t1_s)
    if after is not None:
        m = MotionSample
        query = query.where(or_(m.t_s > after[0], and_(m.t_s == after[0], m.frame > after[1])))
    rows = session.connection().execute(query.limit(limit)).all()
    return _series(rows, source_id)


def count_samples(session: Session, source_id: int, t0_s: float | None = None,
                  t1_s: float | None = None) -> int:
    """How many samples a source has (with ``t0_s <= t < t1_s`` when bounds are given)."""
    query = select(func.count()).select_from(MotionSample).where(
        MotionSample.source_id == source_id)
    if t0_s is not None:
        query = query.where(MotionSample.t_s >= t0_s)
    if t1_s is not None:
        query = query.where(MotionSample.t_s < t1_s)
    return int(session.scalar(query) or 0)


def time_span(session: Session, source_id: int) -> tuple[float, float] | None:
    """(first t_s, last t_s) of a source's samples, or None when it has none."""
    query = select(func.min(MotionSample.t_s), func.max(MotionSample.t_s)).where(
        MotionSample.source_id == source_id)
    first, last = session.execute(query).one()
    return None if first is None else (float(first), float(last))
