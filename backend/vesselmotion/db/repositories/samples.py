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
from sqlalchemy import func, select
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from ...motion.series import DOFS, MotionSeries
from ..models import MotionSample
from ._dialect import insert_ignoring_conflicts

__all__ = ["SAMPLE_COLUMNS", "insert_samples", "rows_from_series", "samples_in_range",
           "count_samples", "time_span"]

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
    if connection.dialect.name == "postgresql" and connection.dialect.driver == "psycopg":
        return sum(_copy_batch(connection, source_id, b) for b in _batches(rows, 10 * BATCH_ROWS))
    statement = insert_ignoring_conflicts(session, MotionSample.__table__, ["source_id", "frame"])
    inserted = 0
    for batch in _batches(rows, BATCH_ROWS):
        params = [dict(zip(SAMPLE_COLUMNS, row), source_id=source_id) for row in batch]
        inserted += connection.execute(statement, params).rowcount
    return inserted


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


def samples_in_range(session: Session, source_id: int, t0_s: float | None = None,
                     t1_s: float | None = None) -> MotionSeries:
    """Samples of a source with ``t0_s <= t < t1_s`` (None: unbounded), ordered by time.

    Returns
    -------
    MotionSeries
        NULL motions come back as NaN; ``meta`` holds ``source_id``.
    """
    m = MotionSample
    query = select(m.frame, m.t_s, m.surge, m.sway, m.heave, m.roll, m.pitch, m.yaw,
                   m.rms_px, m.n_points, m.status).where(m.source_id == source_id)
    if t0_s is not None:
        query = query.where(m.t_s >= t0_s)
    if t1_s is not None:
        query = query.where(m.t_s < t1_s)
    # Core execution: plain tuples, without the ORM's per-row bookkeeping (≈ 2x faster).
    rows = session.connection().execute(query.order_by(m.t_s, m.frame)).all()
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


def count_samples(session: Session, source_id: int) -> int:
    """How many samples a source has."""
    query = select(func.count()).select_from(MotionSample).where(
        MotionSample.source_id == source_id)
    return int(session.scalar(query) or 0)


def time_span(session: Session, source_id: int) -> tuple[float, float] | None:
    """(first t_s, last t_s) of a source's samples, or None when it has none."""
    query = select(func.min(MotionSample.t_s), func.max(MotionSample.t_s)).where(
        MotionSample.source_id == source_id)
    first, last = session.execute(query).one()
    return None if first is None else (float(first), float(last))
