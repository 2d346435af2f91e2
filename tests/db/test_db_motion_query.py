"""Motion queries on both databases: the min/max pyramid kept equal to the stored rows,
downsampled answers that keep every bucket's extremes, gaps never joined, Froude scale.

The references: the stored rows themselves (read back whole) and brute-force loops over
them; the synthetic record's values are known sines (tests/resources_support.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from resources_support import add_source, motion_values, sample_rows
from sqlalchemy import text

from vesselmotion.analysis.downsample import bucket_edges, summarise_blocks
from vesselmotion.api import motion_queries
from vesselmotion.api.motion_queries import MotionQuery, query_motions
from vesselmotion.db import migrate
from vesselmotion.db.models import BLOCK_LEVELS_S
from vesselmotion.db.repositories import sample_blocks, sources
from vesselmotion.db.repositories.samples import insert_samples, samples_in_range
from vesselmotion.db.session import make_engine, session_factory, session_scope
from vesselmotion.motion.series import DOFS


def _stored_blocks(session, source_id: int, level: int):  # noqa: ANN001, ANN202
    return sample_blocks.read_blocks(session.connection(), source_id, level, -10**12, 10**12,
                                     DOFS)


def _expected_blocks(session, source_id: int, level: int):  # noqa: ANN001, ANN202
    stored = samples_in_range(session, source_id)
    values = np.where(stored.ok[:, None], stored.motions, np.nan)
    return summarise_blocks(stored.t_s, values, stored.ok, BLOCK_LEVELS_S[level], 3 / 25.0)


def _same(a, b) -> None:  # noqa: ANN001
    for name in ("block", "n_rows", "n_valid", "t_first_s", "t_last_s", "valid_first_s",
                 "valid_last_s", "gap_start_s", "gap_end_s", "gap_longest_s", "minimum",
                 "maximum", "t_min_s", "t_max_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_blocks_stay_equal_to_the_stored_rows_whatever_order_they_come_in(session) -> None:  # noqa: ANN001
    rows = sample_rows(9000, lost=range(100, 140), outage=(4000, 4300), hole=(7000, 7100))
    source_id = add_source(session)
    # Out of order, one batch re-sent whole, one overlapping the stored rows by half.
    for part in (rows[3000:6000], rows[:2000], rows[:2000], rows[1000:3000], rows[6000:]):
        insert_samples(session, source_id, part)
    for level in range(len(BLOCK_LEVELS_S)):
        _same(_stored_blocks(session, source_id, level), _expected_blocks(session, source_id, level))
    assert sample_blocks.rows_estimate(session.connection(), source_id, None, None) == len(rows)


def test_a_new_batch_inside_a_stored_block_refreshes_it(session) -> None:  # noqa: ANN001
    rows = sample_rows(600)
    source_id = add_source(session)
    insert_samples(session, source_id, rows[::2])  # even frames first, odd ones later
    insert_samples(session, source_id, rows[1::2])
    for level in range(len(BLOCK_LEVELS_S)):
        _same(_stored_blocks(session, source_id, level), _expected_blocks(session, source_id, level))


def _query(session, source_id: int, **fields):  # noqa: ANN001, ANN202
    source = sources.get_source(session, source_id)
    scale = fields.pop("scale", 1.0)
    return query_motions(session, source, scale, MotionQuery(**fields))


def _pairs(answer, dof: str) -> list[tuple[float, float]]:  # noqa: ANN001
    p = answer.series[dof]
    return list(zip(p.t_s.tolist(), p.values.tolist()))


@pytest.fixture
def day_like(session):  # noqa: ANN001, ANN201
    """20 minutes at 25 Hz with lost frames, a 2-minute outage and a 30-s hole."""
    rows = sample_rows(30_000, lost=range(5000, 30_000, 997), outage=(10_000, 13_000),
                       hole=(20_000, 20_750))
    return add_source(session, rows), rows


@pytest.mark.parametrize(("points", "block_s"), [(100, 10.0), (500, 1.0)])
def test_an_answer_from_the_pyramid_keeps_every_bucket_extreme_exactly(  # noqa: ANN001
        session, day_like, monkeypatch, points, block_s) -> None:
    source_id, rows = day_like
    monkeypatch.setattr(motion_queries, "RAW_ROWS_FOR_POINTS", 0)
    answer = _query(session, source_id, points=points, dofs=("heave", "roll"))
    assert answer.resolution == f"blocks of {block_s:g} s" and answer.n_samples == len(rows)
    good = [r for r in rows if r[10] == "ok"]
    t = np.array([r[1] for r in good])
    for dof, column in (("heave", 4), ("roll", 5)):
        y = np.array([r[column] for r in good])
        got = set(_pairs(answer, dof))
        assert len(got) <= points
        assert (t[0], y[0]) in got and (t[-1], y[-1]) in got  # first and last samples
        edges = bucket_edges(t[0], t[-1], points // 4, block_s)
        for k in range(edges.size - 1):
            inside = (t >= edges[k]) & ((t < edges[k + 1]) | (k == edges.size - 2))
            if inside.any():
                i_lo = np.flatnonzero(inside)[np.argmin(y[inside])]
                i_hi = np.flatnonzero(inside)[np.argmax(y[inside])]
                assert (t[i_lo], y[i_lo]) in got and (t[i_hi], y[i_hi]) in got, k


@pytest.mark.parametrize("from_blocks", [False, True])
def test_no_line_is_drawn_across_a_gap(session, day_like, monkeypatch, from_blocks) -> None:  # noqa: ANN001
    source_id, rows = day_like
    if from_blocks:
        monkeypatch.setattr(motion_queries, "RAW_ROWS_FOR_POINTS", 0)
    answer = _query(session, source_id, points=100, dofs=("sway",))
    assert answer.gaps_exact is not from_blocks
    bad = [r[1] for r in rows if r[10] != "ok"]
    holes = [(rows[19_999][1], rows[20_000][1])]  # the 30-s hole: frames 20000.. not stored
    p = answer.series["sway"]
    joined = [(a, b) for k, (a, b) in enumerate(zip(p.t_s[:-1], p.t_s[1:])) if not p.breaks[k]]
    bad_t = np.array(bad)
    for a, b in joined:
        assert not np.any((bad_t > a) & (bad_t < b)), (a, b)
        assert not any(a < h1 and b > h0 for h0, h1 in holes), (a, b)
    outage = (rows[9_999][1], rows[13_000][1])  # measured samples on either side
    spans = list(zip(answer.gaps.start_s.tolist(), answer.gaps.end_s.tolist()))
    assert any(a <= outage[0] and b >= outage[1] for a, b in spans)
    if not from_blocks:
        assert outage in spans  # exact from raw rows


def test_prototype_scale_applies_froude(session) -> None:  # noqa: ANN001
    rows = sample_rows(500)
    source_id = add_source(session, rows, scale=100.0)
    model = _query(session, source_id, dofs=("heave", "roll"))
    proto = _query(session, source_id, dofs=("heave", "roll"), prototype=True, scale=100.0)
    assert proto.scale == "prototype (1:100 Froude)"
    np.testing.assert_allclose(proto.series["heave"].t_s, model.series["heave"].t_s * 10.0)
    np.testing.assert_allclose(proto.series["heave"].values, model.series["heave"].values * 100)
    np.testing.assert_allclose(proto.series["roll"].values, model.series["roll"].values)
    t = np.array([r[1] for r in rows])
    np.testing.assert_allclose(model.series["heave"].values, motion_values(t)[:, 2])
    # A prototype range is converted back: [10 s, 20 s) prototype = [1 s, 2 s) model.
    window = _query(session, source_id, dofs=("heave",), prototype=True, scale=100.0,
                    t0_s=10.0, t1_s=20.0)
    assert window.series["heave"].t_s.tolist() == pytest.approx(np.arange(25, 50) / 25 * 10)


def test_a_raw_answer_beyond_the_limit_is_refused(session, monkeypatch) -> None:  # noqa: ANN001
    from fastapi import HTTPException

    source_id = add_source(session, sample_rows(3000))
    monkeypatch.setattr(motion_queries, "MAX_RAW_ROWS", 1000)
    with pytest.raises(HTTPException) as refused:
        _query(session, source_id)
    assert refused.value.status_code == 422 and "ask for points=N" in refused.value.detail
    assert _query(session, source_id, points=100).n_samples == 3000
    assert _query(session, source_id, t0_s=0.0, t1_s=20.0).n_samples == 500


def test_an_empty_range_answers_nothing(session) -> None:  # noqa: ANN001
    source_id = add_source(session, sample_rows(100))
    for fields in ({"t0_s": 50.0}, {"t1_s": -1.0}):
        answer = _query(session, source_id, points=10, **fields)
        assert answer.n_samples == 0 and all(p.t_s.size == 0 for p in answer.series.values())
    assert _query(session, add_source(session)).n_samples == 0


def test_the_migration_summarises_samples_stored_before_it(db_url: str) -> None:
    migrate.upgrade(db_url, "0004_alarms")
    engine = make_engine(db_url)
    rows = sample_rows(3000, lost=range(10, 20), hole=(1000, 1100))
    with engine.begin() as connection:
        for statement in ("INSERT INTO berths (id, name, criteria_overrides, created_at) "
                          "VALUES (1, 'Q', '{}', CURRENT_TIMESTAMP)",
                          "INSERT INTO cameras (id, berth_id, name, created_at) "
                          "VALUES (1, 1, 'c', CURRENT_TIMESTAMP)",
                          "INSERT INTO vessels (id, name, scale, vessel_json, created_at) "
                          "VALUES (1, 'v', 1, '{}', CURRENT_TIMESTAMP)",
                          "INSERT INTO sources (id, kind, berth_id, camera_id, vessel_id, uri, "
                          "status, fps, created_at) VALUES (1, 'recording', 1, 1, 1, 'x', "
                          "'ready', 25, CURRENT_TIMESTAMP)"):
            connection.execute(text(statement))
        connection.execute(text(
            "INSERT INTO motion_samples (source_id, frame, t_s, surge, sway, heave, roll, pitch, "
            "yaw, rms_px, n_points, status) VALUES (1, :f, :t, :a, :b, :c, :d, :e, :g, :r, :n, :s)"),
            [dict(zip("ftabcdegrns", [None if isinstance(v, float) and math.isnan(v) else v
                                       for v in row])) for row in rows])
    migrate.upgrade(db_url)
    try:
        with session_scope(session_factory(engine)) as session:
            for level in range(len(BLOCK_LEVELS_S)):
                _same(_stored_blocks(session, 1, level), _expected_blocks(session, 1, level))
    finally:
        engine.dispose()


def test_a_writer_waits_for_another_writing_the_same_blocks(engine) -> None:  # noqa: ANN001
    """Worker 1 has written rows but not committed when worker 2 writes rows of the same
    blocks: worker 2 must wait and then summarise both, or its blocks would miss worker
    1's rows (PostgreSQL: the per-source lock; SQLite: its single writer)."""
    import threading
    import time

    factory = session_factory(engine)
    with session_scope(factory) as session:
        source_id = add_source(session)
    rows = sample_rows(2000, lost=range(0, 2000, 37))
    first, second = rows[0::2], rows[1::2]  # every block holds rows of both
    written = threading.Event()
    errors = []

    def worker_1() -> None:
        try:
            with session_scope(factory) as session:
                insert_samples(session, source_id, first)
                written.set()
                time.sleep(0.5)  # worker 2 starts meanwhile
        except Exception as err:  # noqa: BLE001 - reported below
            errors.append(err)
            written.set()

    thread = threading.Thread(target=worker_1)
    thread.start()
    written.wait(30)
    with session_scope(factory) as session:
        insert_samples(session, source_id, second)
    thread.join()
    assert errors == []
    with session_scope(factory) as session:
        for level in range(len(BLOCK_LEVELS_S)):
            _same(_stored_blocks(session, source_id, level),
                  _expected_blocks(session, source_id, level))
