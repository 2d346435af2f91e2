"""Motion-query benchmark: a day at 25 Hz from PostgreSQL as a 2,000-point series (a script).

Loads 2,160,000 rows (24 h at 25 frames/s: moored-ship-like motions, one lost frame in
2,000 at random, a 10-minute ``no_signal`` outage and a 30-s hole without rows) into a
throwaway PostgreSQL schema migrated to the head revision, through the bulk writer
(``insert_samples``: binary COPY, which also keeps the min/max pyramid current), then
times, as the median of several runs:

1. ``query_motions`` (the endpoint's work without HTTP), points=2000, all six motions and
   heave alone;
2. the same through the HTTP API (``GET /api/v1/sources/{id}/motions?points=2000``) with a
   TestClient: routing, auth, JSON encoding included;
3. for comparison, the plain way: every raw row of the day into numpy (one SELECT through
   binary COPY) and the same downsampler.

The schema is dropped at the end.

    .venv/bin/python benchmarks/motion_query.py [--rows 2160000] [--runs 5]
        [--postgres-url postgresql+psycopg://postgres@127.0.0.1:5432/test]

The URL also comes from VM_BENCH_POSTGRES_URL or VM_TEST_POSTGRES_URL. Target: <= 300 ms.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from urllib.parse import quote

import numpy as np
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text

from vesselmotion.analysis.downsample import select_indices
from vesselmotion.api.app import create_app
from vesselmotion.api.motion_queries import MotionQuery, query_motions
from vesselmotion.db import migrate
from vesselmotion.db.repositories import berths, cameras, sample_blocks, sources, vessels
from vesselmotion.db.repositories.samples import insert_samples
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.settings import load_settings

FPS = 25.0
POINTS = 2000
BATCH = 100_000
TARGET_MS = 300.0
_OUTAGE = (6 * 3600.0, 6 * 3600.0 + 600.0)  # no_signal rows
_HOLE = (15 * 3600.0, 15 * 3600.0 + 30.0)   # no rows at all


def _batch(start: int, stop: int, rng: np.random.Generator) -> list[tuple]:
    frame = np.arange(start, stop)
    t = frame / FPS
    motions = np.column_stack([a * np.sin(2 * np.pi * t / p) + 0.01 * a * rng.standard_normal(t.size)
                               for a, p in ((0.3, 60), (0.2, 45), (0.1, 9), (0.5, 11),
                                            (0.2, 13), (0.4, 120))])
    lost = rng.random(t.size) < 1 / 2000
    outage = (t >= _OUTAGE[0]) & (t < _OUTAGE[1])
    keep = ~((t >= _HOLE[0]) & (t < _HOLE[1]))
    status = np.where(outage, "no_signal", np.where(lost, "lost", "ok"))
    bad = status != "ok"
    motions[bad] = np.nan
    rows = zip(frame.tolist(), t.tolist(), *motions.T.tolist(),
               np.where(bad, np.nan, 0.12).tolist(), np.where(bad, 0, 14).tolist(),
               status.tolist())
    return [row for row, k in zip(rows, keep.tolist()) if k]


def _load(factory, rows: int) -> tuple[int, float]:  # noqa: ANN001
    with session_scope(factory) as session:
        berth = berths.create_berth(session, "bench quay")
        camera = cameras.create_camera(session, berth.id, "bench cam")
        vessel = vessels.create_vessel(session, "bench vessel", {"name": "bench vessel"}, scale=1)
        spec = sources.SourceSpec("recording", berth.id, camera.id, vessel.id, "bench.mp4",
                                  fps=FPS)
        source_id = sources.create_source(session, spec).id
    rng = np.random.default_rng(1)
    spent = 0.0
    for start in range(0, rows, BATCH):
        batch = _batch(start, min(rows, start + BATCH), rng)
        begin = time.perf_counter()
        with session_scope(factory) as session:
            insert_samples(session, source_id, batch)
        spent += time.perf_counter() - begin
    return source_id, spent


def _median_ms(run: Callable[[], object], runs: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(runs):
        begin = time.perf_counter()
        result = run()
        times.append((time.perf_counter() - begin) * 1000.0)
    return statistics.median(times), result


def _schema_url(base: str, schema: str) -> str:
    sep = "&" if "?" in base else "?"
    return f"{base}{sep}options={quote(f'-csearch_path={schema}')}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", type=int, default=2_160_000)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--postgres-url", default=os.environ.get(
        "VM_BENCH_POSTGRES_URL", os.environ.get("VM_TEST_POSTGRES_URL",
                                                "postgresql+psycopg://postgres@127.0.0.1:5432/test")))
    args = parser.parse_args()
    # A handler on the root logger keeps alembic.ini's INFO configuration out of the figures.
    logging.basicConfig(level=logging.WARNING)
    schema = f"bench_query_{uuid.uuid4().hex[:8]}"
    admin = create_engine(args.postgres_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f"CREATE SCHEMA {schema}"))
    url = _schema_url(args.postgres_url, schema)
    try:
        _run(url, args)
    finally:
        with admin.connect() as connection:
            connection.execute(text(f"DROP SCHEMA {schema} CASCADE"))
        admin.dispose()


def _run(url: str, args: argparse.Namespace) -> None:
    migrate.upgrade(url)
    engine = make_engine(url)
    factory = session_factory(engine)
    source_id, load_s = _load(factory, args.rows)
    with engine.connect().execution_options(isolation_level="AUTOCOMMIT") as connection:
        connection.execute(text("VACUUM ANALYZE motion_samples"))
        connection.execute(text("VACUUM ANALYZE motion_sample_blocks"))
    print(f"loaded {args.rows:,} rows in {load_s:.1f} s ({args.rows / load_s:,.0f} rows/s, "
          "min/max pyramid included)")
    figures = []
    for dofs in (("surge", "sway", "heave", "roll", "pitch", "yaw"), ("heave",)):
        def repository_call(dofs=dofs) -> object:  # noqa: ANN001
            with session_scope(factory) as session:
                source = sources.get_source(session, source_id)
                return query_motions(session, source, 1.0, MotionQuery(dofs=dofs, points=POINTS))
        ms, answer = _median_ms(repository_call, args.runs)
        n_out = max(len(p.t_s) for p in answer.series.values())
        figures.append((f"query_motions, {len(dofs)} dof(s)", ms,
                        f"{answer.n_samples:,} samples -> <= {n_out} points/dof, "
                        f"{answer.resolution}, {len(answer.gaps)} gaps"))
    with tempfile.TemporaryDirectory() as data_dir:
        settings = load_settings(env_file=None, data_dir=Path(data_dir), database_url=url,
                                 anonymous_role="viewer")
        client = TestClient(create_app(settings))
        for query, label in ((f"points={POINTS}", "6 dofs"), (f"points={POINTS}&dofs=heave",
                                                              "heave")):
            path = f"/api/v1/sources/{source_id}/motions?{query}"
            ms, response = _median_ms(lambda path=path: client.get(path), args.runs)
            assert response.status_code == 200, response.text
            figures.append((f"HTTP GET ...?{query}", ms, f"{len(response.content):,} bytes, {label}"))
        client.close()

    def plain() -> object:
        with session_scope(factory) as session:
            raw = sample_blocks.raw_columns(session.connection(), source_id, None, None, ("heave",))
            ok = raw.valid & np.isfinite(raw.values[:, 0])
            return select_indices(raw.t_s[ok], raw.values[ok, 0], POINTS)
    ms, _ = _median_ms(plain, min(args.runs, 3))
    figures.append(("plain: every row of heave into numpy + downsampler", ms, "for comparison"))
    engine.dispose()
    width = max(len(f[0]) for f in figures)
    print(f"median of {args.runs} runs (target <= {TARGET_MS:g} ms for 24 h -> {POINTS} points):")
    for name, ms, note in figures:
        print(f"  {name:<{width}}  {ms:8.1f} ms   {note}")


if __name__ == "__main__":
    main()
