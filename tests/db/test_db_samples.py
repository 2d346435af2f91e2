"""Motion samples: idempotent batched writes and time-range reads, on both databases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vesselmotion.db.repositories.samples import (count_samples, insert_samples,
                                                  rows_from_series, samples_in_range,
                                                  time_span)
from vesselmotion.motion.series import MotionSeries

NAN = float("nan")


def _rows(frames: range, fps: float = 25.0) -> list[tuple]:
    """Rows whose values encode the frame (surge = frame / 1000 m, roll = -frame / 100 deg)."""
    return [(f, f / fps, f / 1000, 0.5, -0.25, -f / 100, 1.5, 2.5, 0.1, 12, "ok")
            for f in frames]


def test_insert_then_read_back_every_field(session, source_id: int) -> None:
    rows = _rows(range(3)) + [(3, 0.12, None, NAN, None, None, None, None, None, 0, "lost")]
    assert insert_samples(session, source_id, rows) == 4
    series = samples_in_range(session, source_id)
    assert series.frame.tolist() == [0, 1, 2, 3]
    assert series.t_s.tolist() == [0.0, 0.04, 0.08, 0.12]
    np.testing.assert_array_equal(series.motions[1], [0.001, 0.5, -0.25, -0.01, 1.5, 2.5])
    assert series.status == ("ok", "ok", "ok", "lost")
    assert np.isnan(series.motions[3]).all() and math.isnan(series.rms_px[3])
    assert series.n_points.tolist() == [12, 12, 12, 0]
    assert series.meta["source_id"] == source_id


def test_nan_motions_are_stored_as_null(session, source_id: int) -> None:
    from sqlalchemy import select

    from vesselmotion.db.models import MotionSample

    insert_samples(session, source_id, [(0, 0.0, NAN, 1.0, NAN, NAN, NAN, NAN, NAN, 0, "lost")])
    stored = session.execute(select(MotionSample.surge, MotionSample.sway,
                                    MotionSample.rms_px)).one()
    assert tuple(stored) == (None, 1.0, None)


def test_resent_batch_adds_nothing(session, source_id: int) -> None:
    rows = _rows(range(500))
    assert insert_samples(session, source_id, rows) == 500
    assert insert_samples(session, source_id, rows) == 0
    assert count_samples(session, source_id) == 500


def test_insert_belongs_to_the_callers_transaction(session, source_id: int) -> None:
    session.commit()  # keep the source; the samples below are rolled back
    insert_samples(session, source_id, _rows(range(100)))
    insert_samples(session, source_id, _rows(range(50, 150)))  # the conflict path too
    assert count_samples(session, source_id) == 150
    session.rollback()
    assert count_samples(session, source_id) == 0


def test_overlapping_batch_adds_only_new_frames(session, source_id: int) -> None:
    insert_samples(session, source_id, _rows(range(0, 100)))
    assert insert_samples(session, source_id, _rows(range(50, 150))) == 50
    assert count_samples(session, source_id) == 150
    assert samples_in_range(session, source_id).frame.tolist() == list(range(150))


def test_first_copy_of_a_frame_wins(session, source_id: int) -> None:
    first = _rows(range(1))
    again = [(0, 0.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9, "ok")]
    insert_samples(session, source_id, first)
    insert_samples(session, source_id, again)
    assert samples_in_range(session, source_id).motions[0, 0] == 0.0


def test_duplicate_frames_inside_one_batch_count_once(session, source_id: int) -> None:
    rows = _rows(range(10)) + _rows(range(5))
    assert insert_samples(session, source_id, rows) == 10
    assert count_samples(session, source_id) == 10


def test_large_insert_spans_several_batches(session, source_id: int) -> None:
    n = 45_000  # more than one SQLite batch (20,000)
    assert insert_samples(session, source_id, _rows(range(n))) == n
    assert count_samples(session, source_id) == n
    assert time_span(session, source_id) == (0.0, (n - 1) / 25.0)


def test_range_is_half_open_and_ordered_by_time(session, source_id: int) -> None:
    insert_samples(session, source_id, list(reversed(_rows(range(100)))))
    series = samples_in_range(session, source_id, 1.0, 2.0)  # frames 25..49 at 25 fps
    assert series.frame.tolist() == list(range(25, 50))
    assert np.all(np.diff(series.t_s) > 0)
    assert samples_in_range(session, source_id, None, 0.1).frame.tolist() == [0, 1, 2]
    assert samples_in_range(session, source_id, 3.9, None).frame.tolist() == [98, 99]


def test_range_reads_only_the_asked_source(session, source_id: int) -> None:
    from vesselmotion.db.repositories import sources

    other = sources.get_source(session, source_id)
    spec = sources.SourceSpec(kind="stream", berth_id=other.berth_id, camera_id=other.camera_id,
                              vessel_id=other.vessel_id, uri="rtsp://cam/1")
    second = sources.create_source(session, spec).id
    insert_samples(session, source_id, _rows(range(10)))
    insert_samples(session, second, _rows(range(10, 20)))
    assert samples_in_range(session, second).frame.tolist() == list(range(10, 20))
    assert count_samples(session, source_id) == 10


def test_empty_cases(session, source_id: int) -> None:
    assert insert_samples(session, source_id, []) == 0
    series = samples_in_range(session, source_id)
    assert len(series) == 0 and series.motions.shape == (0, 6)
    assert time_span(session, source_id) is None
    insert_samples(session, source_id, _rows(range(10)))
    assert len(samples_in_range(session, source_id, 100.0, 200.0)) == 0


def test_series_round_trip(session, source_id: int) -> None:
    motions = np.arange(18, dtype=float).reshape(3, 6) / 7
    motions[1] = np.nan
    series = MotionSeries(t_s=np.array([0.0, 0.0333, 0.0667]), frame=np.array([0, 1, 2]),
                          motions=motions, rms_px=np.array([0.2, np.nan, 0.3]),
                          n_points=np.array([8, 0, 7]), status=("ok", "occluded", "ok"))
    insert_samples(session, source_id, rows_from_series(series))
    back = samples_in_range(session, source_id)
    np.testing.assert_array_equal(back.t_s, [0.0, 0.0333, 0.0667])
    np.testing.assert_array_equal(back.frame, [0, 1, 2])
    np.testing.assert_array_equal(back.n_points, [8, 0, 7])
    np.testing.assert_array_equal(back.rms_px, [0.2, np.nan, 0.3])
    np.testing.assert_array_equal(np.isnan(back.motions), np.isnan(motions))
    np.testing.assert_allclose(np.nan_to_num(back.motions), np.nan_to_num(motions))
    assert back.status == ("ok", "occluded", "ok")


@pytest.mark.parametrize(("row", "words"), [
    ((0, 0.0, 1.0), "has 11 fields"),
    ((0, NAN, 0, 0, 0, 0, 0, 0, 0, 0, "ok"), "t_s must be finite"),
])
def test_malformed_rows_are_refused(session, source_id: int, row: tuple, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        insert_samples(session, source_id, [row])


def test_range_query_uses_the_source_time_index(session, source_id: int) -> None:
    from sqlalchemy import text

    dialect = session.get_bind().dialect.name
    query = f"SELECT t_s FROM motion_samples WHERE source_id = {source_id} " \
            "AND t_s >= 1 AND t_s < 2 ORDER BY t_s"
    if dialect == "sqlite":
        plan = " ".join(str(r) for r in session.execute(text("EXPLAIN QUERY PLAN " + query)))
    else:
        session.execute(text("SET LOCAL enable_seqscan = off"))  # tiny table: force the choice
        plan = " ".join(r[0] for r in session.execute(text("EXPLAIN " + query)))
    assert "ix_motion_samples_source_id_t_s" in plan
