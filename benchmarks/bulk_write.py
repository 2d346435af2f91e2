"""Bulk-write benchmark of motion samples (a script, not a test).

Writes a 2-million-frame source (25 fps, ≈ 22 h) in batches — each batch its own
transaction, as a worker commits them — into a fresh SQLite file and a throwaway
PostgreSQL schema migrated to the head revision, then prints rows/s, the cost of a
re-sent batch, and the time of range queries over that source.

    .venv/bin/python benchmarks/bulk_write.py [--rows 2000000] [--batch 10000]
        [--postgres-url postgresql+psycopg://postgres@127.0.0.1:5432/test] [--no-postgres]

The PostgreSQL URL also comes from VM_BENCH_POSTGRES_URL or VM_TEST_POSTGRES_URL.
Targets: >= 50,000 rows/s into PostgreSQL, >= 20,000 rows/s into SQLite.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np
from sqlalchemy import create_engine, text

from vesselmotion.db import migrate
from vesselmotion.db.repositories import berths, cameras, sources, vessels
from vesselmotion.db.repositories.samples import insert_samples, samples_in_range
from vesselmotion.db.session import make_engine, session_factory, session_scope

FPS = 25.0
WINDOWS_S = (60.0, 600.0, 3600.0)
TARGETS = {"sqlite": 20_000, "postgresql": 50_000}


@dataclass(frozen=True)
class Result:
    """Figures of one backend."""

    backend: str
    rows: int
    rows_per_s: float
    resend_ms: float
    range_ms: dict[float, tuple[int, float]]  # window s -> (rows returned, median ms)
    plan_uses_index: bool


def _batch(start: int, stop: int) -> list[tuple]:
    """Frames [start, stop): moored-ship-like motions, every 50th frame lost."""
    frame = np.arange(start, stop)
    t = frame / FPS
    motions = np.column_stack([0.3 * np.sin(2 * np.pi * t / period)
                               for period in (60, 45, 9, 11, 13, 120)])
    lost = frame % 50 == 49
    motions[lost] = np.nan
    status = np.where(lost, "lost", "ok").tolist()
    return list(zip(frame.tolist(), t.tolist(), *motions.T.tolist(),
                    np.where(lost, np.nan, 0.12).tolist(), np.where(lost, 0, 14).tolist(),
                    status))


def _make_source(factory) -> int:  # noqa: ANN001
    with session_scope(factory) as session:
        berth = berths.create_berth(session, "bench quay")
        camera = cameras.create_camera(session, berth.id, "bench cam")
        vessel = vessels.create_vessel(session, "bench vessel", {"name": "bench vessel"})
        spec = sources.SourceSpec("recording", berth.id, camera.id, vessel.id, "bench.mp4")
        return sources.create_source(session, spec).id


def _write(factory, source_id: int, rows: int, batch: int) -> float:  # noqa: ANN001
    """Seconds spent inside insert_samples + commit (row generation excluded)."""
    spent = 0.0
    for start in range(0, rows, batch):
        chunk = _batch(start, min(start + batch, rows))
        begin = time.perf_counter()
        with session_scope(factory) as session:
            inserted = insert_samples(session, source_id, chunk)
        spent += time.perf_counter() - begin
        if inserted != len(chunk):
            raise RuntimeError(f"batch at frame {start}: {inserted} of {len(chunk)} inserted")
    return spent


def _resend_ms(factory, source_id: int, batch: int) -> float:  # noqa: ANN001
    chunk = _batch(0, batch)
    begin = time.perf_counter()
    with session_scope(factory) as session:
        inserted = insert_samples(session, source_id, chunk)
    if inserted:
        raise RuntimeError(f"a re-sent batch inserted {inserted} rows")
    return 1000 * (time.perf_counter() - begin)


def _range_ms(factory, source_id: int, rows: int) -> dict[float, tuple[int, float]]:  # noqa: ANN001
    middle_s = rows / FPS / 2
    out = {}
    for window in WINDOWS_S:
        times, count = [], 0
        for _ in range(5):
            with session_scope(factory) as session:
                begin = time.perf_counter()
                count = len(samples_in_range(session, source_id, middle_s, middle_s + window))
                times.append(1000 * (time.perf_counter() - begin))
        out[window] = (count, statistics.median(times))
    return out


def _plan_uses_index(engine, source_id: int) -> bool:  # noqa: ANN001
    query = (f"SELECT * FROM motion_samples WHERE source_id = {source_id} "
             "AND t_s >= 1000 AND t_s < 1600 ORDER BY t_s")
    prefix = "EXPLAIN QUERY PLAN " if engine.dialect.name == "sqlite" else "EXPLAIN "
    with engine.connect() as connection:
        plan = " ".join(str(row) for row in connection.execute(text(prefix + query)))
    return "ix_motion_samples_source_id_t_s" in plan


def run(backend: str, url: str, rows: int, batch: int) -> Result:
    """Migrate ``url``, write ``rows`` samples in batches, time reads."""
    migrate.upgrade(url)
    engine = make_engine(url)
    try:
        factory = session_factory(engine)
        source_id = _make_source(factory)
        seconds = _write(factory, source_id, rows, batch)
        if backend == "postgresql":
            with engine.connect() as connection:  # fresh statistics, as autovacuum would
                connection.execute(text("ANALYZE motion_samples"))
                connection.commit()
        return Result(backend, rows, rows / seconds, _resend_ms(factory, source_id, batch),
                      _range_ms(factory, source_id, rows), _plan_uses_index(engine, source_id))
    finally:
        engine.dispose()


def _postgres_schema(base_url: str) -> tuple[str, str]:
    schema = f"bench_{uuid.uuid4().hex[:10]}"
    admin = create_engine(base_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f"CREATE SCHEMA {schema}"))
    admin.dispose()
    sep = "&" if "?" in base_url else "?"
    return schema, f"{base_url}{sep}options={quote(f'-csearch_path={schema}')}"


def _drop_schema(base_url: str, schema: str) -> None:
    admin = create_engine(base_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f"DROP SCHEMA IF EXISTS {schema} CASCADE"))
    admin.dispose()


def _print(result: Result) -> None:
    target = TARGETS[result.backend]
    verdict = "meets" if result.rows_per_s >= target else "BELOW"
    print(f"{result.backend}: {result.rows:,} rows at {result.rows_per_s:,.0f} rows/s "
          f"({verdict} the {target:,} rows/s target); re-sent batch: {result.resend_ms:.0f} ms, "
          "0 rows added")
    for window, (count, ms) in result.range_ms.items():
        print(f"  range query {window:>6.0f} s of a {result.rows:,}-row source: "
              f"{count:>6,} rows in {ms:7.1f} ms")
    print(f"  plan uses ix_motion_samples_source_id_t_s: {result.plan_uses_index}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=2_000_000)
    parser.add_argument("--batch", type=int, default=10_000, help="rows per transaction")
    parser.add_argument("--postgres-url", default=os.environ.get(
        "VM_BENCH_POSTGRES_URL", os.environ.get(
            "VM_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")))
    parser.add_argument("--no-postgres", action="store_true")
    args = parser.parse_args(argv)
    logging.disable(logging.INFO)  # Alembic's progress lines
    print(f"batches of {args.batch:,} rows, one transaction each; {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as folder:
        _print(run("sqlite", f"sqlite:///{Path(folder) / 'bench.db'}", args.rows, args.batch))
    if args.no_postgres:
        return 0
    schema, url = _postgres_schema(args.postgres_url)
    try:
        _print(run("postgresql", url, args.rows, args.batch))
    finally:
        _drop_schema(args.postgres_url, schema)
    return 0


if __name__ == "__main__":
    sys.exit(main())
