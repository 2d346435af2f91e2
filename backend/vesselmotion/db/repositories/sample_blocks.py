"""The min/max pyramid of motion samples (``motion_sample_blocks``): kept current, read fast.

Every write of samples calls :func:`refresh_blocks` for the time it covered: the stored
rows of the coarsest blocks touched are read back and every level's blocks over them are
recomputed (``analysis.downsample.summarise_blocks``) and upserted. Recomputing from the
stored rows, not merging the batch in, keeps a block equal to what a full read would
give whatever was re-sent or written by another worker; on PostgreSQL a transaction lock
per source (taken before the samples are written) orders concurrent writers so that the
read-back sees every committed row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sqlalchemy import text
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.engine import Connection

from ...analysis.downsample import GAP_PERIODS, BlockSummary, summarise_blocks
from ...motion.series import DOFS
from ..models import BLOCK_LEVELS_S, MotionSampleBlock
from ._numpy import float_columns, is_postgres, nan_if_null

__all__ = ["refresh_blocks", "read_blocks", "lock_source", "max_step_s", "sample_period_s",
           "raw_columns", "RawColumns", "rows_estimate", "columns_of_rows", "BLOCK_LEVELS_S"]

_LOCK_CLASS = 0x766D  # "vm": the advisory-lock namespace of sample writes
_PERIOD_PROBE_ROWS = 1000
_BLOCK_FIELDS = ("n_rows", "n_valid", "t_first_s", "t_last_s", "valid_first_s", "valid_last_s",
                 "gap_start_s", "gap_end_s", "gap_longest_s")


def _dof_fields(dof: str) -> tuple[str, str, str, str]:
    return f"{dof}_min", f"{dof}_max", f"{dof}_t_min_s", f"{dof}_t_max_s"


@dataclass(frozen=True)
class RawColumns:
    """Samples as columns: ``t_s`` (n,), ``values`` (n, k) for the asked dofs (NaN where
    not measured), ``valid`` (n,) True where status is "ok"."""

    t_s: np.ndarray
    values: np.ndarray
    valid: np.ndarray


def lock_source(connection: Connection, source_id: int) -> None:
    """PostgreSQL: hold the source's write lock until the transaction ends (no-op elsewhere:
    SQLite has one writer at a time anyway)."""
    if is_postgres(connection):
        connection.execute(text("SELECT pg_advisory_xact_lock(:k, :s)"),
                           {"k": _LOCK_CLASS, "s": int(source_id)})


def raw_columns(connection: Connection, source_id: int, t0_s: float | None, t1_s: float | None,
                dofs: tuple[str, ...] = DOFS) -> RawColumns:
    """Samples with ``t0_s <= t < t1_s`` (None: unbounded), ordered by time, as numpy columns."""
    unknown = [d for d in dofs if d not in DOFS]
    if unknown:
        raise ValueError(f"unknown dofs {unknown}; use {', '.join(DOFS)}")
    picked = [nan_if_null(connection, d) for d in dofs]
    where, params = ["source_id = ?"], [int(source_id)]
    if t0_s is not None:
        where.append("t_s >= ?")
        params.append(float(t0_s))
    if t1_s is not None:
        where.append("t_s < ?")
        params.append(float(t1_s))
    ok = nan_if_null(connection, "CASE WHEN status = 'ok' THEN 1.0 ELSE 0.0 END")
    picked = picked or [nan_if_null(connection, "0.0")]
    sql = (f"SELECT t_s, {ok}, {', '.join(picked)} FROM motion_samples "
           f"WHERE {' AND '.join(where)} ORDER BY t_s")
    cols = float_columns(connection, sql, params, 2 + max(len(dofs), 1))
    return RawColumns(cols[:, 0], cols[:, 2:2 + len(dofs)], cols[:, 1] > 0.5)


def sample_period_s(connection: Connection, source_id: int, fps: float | None) -> float:
    """The source's sample period: 1 / fps when known, else the median step of its first rows."""
    if fps and fps > 0:
        return 1.0 / float(fps)
    sql = "SELECT t_s FROM motion_samples WHERE source_id = ? ORDER BY t_s LIMIT ?"
    t = float_columns(connection, sql, (int(source_id), _PERIOD_PROBE_ROWS), 1)[:, 0]
    steps = np.diff(t)
    steps = steps[steps > 0]
    return float(np.median(steps)) if steps.size else 1.0


def max_step_s(period_s: float) -> float:
    """Longest step between measured samples that is not a gap: GAP_PERIODS periods."""
    return GAP_PERIODS * period_s


def columns_of_rows(rows: list[tuple]) -> RawColumns:
    """Sample rows ``(frame, t_s, surge..yaw, rms_px, n_points, status)`` (NULL motions as
    None) as columns."""
    n = len(rows)
    nan = math.nan
    # fromiter over the rows is ~4x faster than transposing them with zip(*rows).
    t = np.fromiter((r[1] for r in rows), float, n)
    values = np.fromiter((nan if v is None else v for r in rows for v in r[2:8]), float,
                         6 * n).reshape(n, 6)
    return RawColumns(t, values, np.fromiter((r[10] == "ok" for r in rows), bool, n))


def _count_between(connection: Connection, source_id: int, t_lo_s: float, t_hi_s: float) -> int:
    sql = (f"SELECT {nan_if_null(connection, 'count(*)')} FROM motion_samples "
           "WHERE source_id = ? AND t_s >= ? AND t_s <= ?")
    return int(float_columns(connection, sql, (int(source_id), t_lo_s, t_hi_s), 1)[0, 0])


def _window_rows(connection: Connection, source_id: int, window: tuple[float, float],
                 written: RawColumns | None) -> RawColumns:
    """The stored rows of ``window``; with ``written`` (rows just stored, all new), only the
    rows outside their time span are read back, unless others lie inside it too."""
    if written is None or written.t_s.size == 0:
        return raw_columns(connection, source_id, *window)
    lo, hi = float(written.t_s.min()), float(written.t_s.max())
    if _count_between(connection, source_id, lo, hi) != written.t_s.size:
        return raw_columns(connection, source_id, *window)
    before = raw_columns(connection, source_id, window[0], lo)
    after = raw_columns(connection, source_id, math.nextafter(hi, math.inf), window[1])
    t = np.concatenate([before.t_s, written.t_s, after.t_s])
    order = np.argsort(t, kind="stable")
    values = np.concatenate([before.values, written.values, after.values])
    return RawColumns(t[order], values[order],
                      np.concatenate([before.valid, written.valid, after.valid])[order])


def refresh_blocks(connection: Connection, source_id: int, t_lo_s: float, t_hi_s: float,
                   period_s: float, written: RawColumns | None = None) -> int:
    """Recompute every level's blocks over [t_lo_s, t_hi_s] from the stored rows.

    ``written``: the rows this transaction has just stored (all of them new), which need
    not be read back.

    Returns
    -------
    int
        Block rows written.
    """
    top = BLOCK_LEVELS_S[-1]
    window = (math.floor(t_lo_s / top) * top, (math.floor(t_hi_s / top) + 1) * top)
    raw = _window_rows(connection, source_id, window, written)
    if raw.t_s.size == 0:
        return 0
    parts = [(level, summarise_blocks(raw.t_s, raw.values, raw.valid, block_s,
                                      max_step_s(period_s)))
             for level, block_s in enumerate(BLOCK_LEVELS_S)]
    if is_postgres(connection):
        return _copy_upsert(connection, source_id, parts)
    names = [c.name for c in MotionSampleBlock.__table__.columns]
    records = [dict(zip(names, row)) for level, summary in parts
               for row in _tuples(source_id, level, summary)]
    _upsert(connection, records)
    return len(records)


def _tuples(source_id: int, level: int, s: BlockSummary) -> list[tuple]:
    """Block rows in table column order (NULL for NaN)."""
    floats = [s.t_first_s, s.t_last_s, s.valid_first_s, s.valid_last_s, s.gap_start_s,
              s.gap_end_s, s.gap_longest_s]
    for j in range(len(DOFS)):
        floats += [s.minimum[:, j], s.maximum[:, j], s.t_min_s[:, j], s.t_max_s[:, j]]
    columns = [np.where(np.isfinite(c), c, np.nan).tolist() for c in floats]
    columns = [[None if v != v else v for v in c] for c in columns]
    n = s.block.size
    return list(zip([source_id] * n, [level] * n, s.block.tolist(), s.n_rows.tolist(),
                    s.n_valid.tolist(), *columns))


def _upsert(connection: Connection, records: list[dict]) -> None:
    """Other databases: INSERT ... ON CONFLICT DO UPDATE, a few thousand rows a statement."""
    table = MotionSampleBlock.__table__
    module = postgresql if connection.dialect.name == "postgresql" else sqlite
    statement = module.insert(table)
    keys = ("source_id", "level", "block")
    statement = statement.on_conflict_do_update(
        index_elements=list(keys),
        set_={c.name: statement.excluded[c.name] for c in table.columns if c.name not in keys})
    for start in range(0, len(records), 5000):
        connection.execute(statement, records[start:start + 5000])


_TEMP = "_vm_blocks_in"


def _copy_upsert(connection: Connection, source_id: int,
                 parts: list[tuple[int, BlockSummary]]) -> int:
    """PostgreSQL: binary COPY into a temp table, then one INSERT ... ON CONFLICT DO UPDATE."""
    names = [c.name for c in MotionSampleBlock.__table__.columns]
    types = ["int4", "int2", "int8", "int4", "int4"] + ["float8"] * (len(names) - 5)
    rows = [row for level, summary in parts for row in _tuples(source_id, level, summary)]
    listed = ", ".join(names)
    updates = ", ".join(f"{n} = EXCLUDED.{n}" for n in names[3:])
    with connection.connection.driver_connection.cursor() as cursor:
        cursor.execute(f"CREATE TEMP TABLE IF NOT EXISTS {_TEMP} "
                       f"(LIKE motion_sample_blocks INCLUDING DEFAULTS) ON COMMIT DELETE ROWS")
        with cursor.copy(f"COPY {_TEMP} ({listed}) FROM STDIN (FORMAT BINARY)") as copy:
            copy.set_types(types)
            for row in rows:
                copy.write_row(row)
        cursor.execute(f"INSERT INTO motion_sample_blocks ({listed}) SELECT {listed} FROM {_TEMP} "
                       f"ON CONFLICT (source_id, level, block) DO UPDATE SET {updates}")
        cursor.execute(f"DELETE FROM {_TEMP}")
    return len(rows)


def rows_estimate(connection: Connection, source_id: int, t0_s: float | None,
                  t1_s: float | None) -> int:
    """Rows of the coarsest blocks overlapping [t0_s, t1_s): an upper bound of the rows there."""
    top = BLOCK_LEVELS_S[-1]
    where, params = ["source_id = ?", "level = ?"], [int(source_id), len(BLOCK_LEVELS_S) - 1]
    if t0_s is not None:
        where.append("block >= ?")
        params.append(math.floor(t0_s / top))
    if t1_s is not None:
        where.append("block <= ?")
        params.append(math.floor(t1_s / top))
    sql = (f"SELECT {nan_if_null(connection, 'sum(n_rows)')} FROM motion_sample_blocks "
           f"WHERE {' AND '.join(where)}")
    total = float_columns(connection, sql, params, 1)[0, 0]
    return 0 if total != total else int(total)


def read_blocks(connection: Connection, source_id: int, level: int, first: int, last: int,
                dofs: tuple[str, ...]) -> BlockSummary:
    """Blocks ``first <= block < last`` of a level that hold rows, ascending.

    ``minimum`` and the other per-dof arrays have one column per name in ``dofs``.
    """
    fields = ["block", *_BLOCK_FIELDS]
    for dof in dofs:
        if dof not in DOFS:
            raise ValueError(f"unknown dof {dof!r}; use {', '.join(DOFS)}")
        fields.extend(_dof_fields(dof))
    picked = ", ".join(nan_if_null(connection, f) for f in fields)
    sql = (f"SELECT {picked} FROM motion_sample_blocks WHERE source_id = ? AND level = ? "
           "AND block >= ? AND block < ? ORDER BY block")
    cols = float_columns(connection, sql, (int(source_id), int(level), int(first), int(last)),
                         len(fields))
    k = len(dofs)
    per_dof = cols[:, 1 + len(_BLOCK_FIELDS):].reshape(-1, k, 4)
    return BlockSummary(
        block=cols[:, 0].astype(np.int64), n_rows=cols[:, 1].astype(np.int64),
        n_valid=cols[:, 2].astype(np.int64), t_first_s=cols[:, 3], t_last_s=cols[:, 4],
        valid_first_s=cols[:, 5], valid_last_s=cols[:, 6], gap_start_s=cols[:, 7],
        gap_end_s=cols[:, 8], gap_longest_s=cols[:, 9], minimum=per_dof[:, :, 0],
        maximum=per_dof[:, :, 1], t_min_s=per_dof[:, :, 2], t_max_s=per_dof[:, :, 3])
