"""Frame numbering, gap rows, the drop-oldest queue, back-off, meters and the batch writer."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from vesselmotion.db.repositories.samples import SAMPLE_COLUMNS
from vesselmotion.ingest.stream_parts import (NO_SIGNAL, SAMPLE_FIELDS, Backoff, BatchWriter,
                                              DropOldestQueue, FrameNumberer, Gap, LatencyStats,
                                              RateMeter, gap_rows)


def test_rows_have_the_sample_tables_columns():
    assert SAMPLE_FIELDS == SAMPLE_COLUMNS


def test_frames_are_numbered_from_their_timestamps_within_a_connection():
    numberer = FrameNumberer(25.0)
    # Times 0, 40, 80 ms, then 200 ms: frames 3 and 4 were lost in between.
    got = [numberer.number(t, t, new_connection=(k == 0)) for k, t in enumerate([0.0, 0.04, 0.08, 0.2])]
    assert [i for i, _ in got] == [0, 1, 2, 5]
    assert [g for _, g in got[:3]] == [None, None, None]
    assert got[3][1] == Gap(first_index=3, n_frames=2, t_before_s=0.08, t_after_s=0.2)


def test_a_repeated_timestamp_is_not_a_new_frame():
    numberer = FrameNumberer(25.0)
    numberer.number(10.0, 1.0, True)
    assert numberer.number(10.001, 1.0, False) == (None, None)
    assert numberer.number(10.04, 1.04, False)[0] == 1


def test_a_reconnect_is_bridged_by_the_capture_times():
    # The new connection's timestamps restart at 0; 3 s passed: 75 intervals, 74 missing.
    numberer = FrameNumberer(25.0, last_index=99, last_t_s=1000.0)
    index, gap = numberer.number(1003.0, 0.0, new_connection=True)
    assert index == 174 and gap == Gap(100, 74, 1000.0, 1003.0)
    assert numberer.number(1003.04, 0.04, False) == (175, None)


def test_a_camera_clock_jump_falls_back_to_capture_times():
    numberer = FrameNumberer(10.0)
    numberer.number(50.0, 7.0, True)
    # The RTP clock jumped back (camera restart) while 0.1 s passed: the next frame.
    assert numberer.number(50.1, 0.5, False) == (1, None)


def test_frames_without_timestamps_count_by_arrival_and_late_is_not_lost():
    numberer = FrameNumberer(10.0)
    # 0.09 and 0.19 s late arrivals are the next frames; 0.3 s (3 intervals) lost two.
    times = [0.0, 0.09, 0.28, 0.58]
    got = [numberer.number(t, None, k == 0) for k, t in enumerate(times)]
    assert [i for i, _ in got] == [0, 1, 2, 5]
    assert got[3][1] == Gap(3, 2, 0.28, 0.58)


def test_numberer_arguments_are_checked():
    with pytest.raises(ValueError, match="fps"):
        FrameNumberer(0.0)
    with pytest.raises(ValueError, match="both"):
        FrameNumberer(25.0, last_index=3)


def test_gap_rows_one_per_frame_spread_between_the_neighbours():
    rows = gap_rows(Gap(10, 3, 100.0, 100.16), fps=25.0)
    assert [r[0] for r in rows] == [10, 11, 12]
    assert [r[1] for r in rows] == pytest.approx([100.04, 100.08, 100.12])
    assert all(r[2:9] == (None,) * 7 and r[9] == 0 and r[10] == NO_SIGNAL for r in rows)


def test_long_gaps_get_one_row_per_second():
    # 20 minutes at 25 fps (30 000 missing frames) with a 10-minute per-frame limit.
    gap = Gap(1, 29_999, 0.0, 1200.0)
    rows = gap_rows(gap, fps=25.0, per_frame_limit_s=600.0)
    assert len(rows) == 1199
    assert rows[0][0] == 25 and rows[0][1] == pytest.approx(1.0)
    assert rows[-1][0] == 29_975 and rows[-1][1] == pytest.approx(1199.0)


def test_an_empty_gap_has_no_rows():
    assert gap_rows(Gap(5, 0, 1.0, 1.04), fps=25.0) == []


def test_the_full_queue_drops_its_oldest_and_counts():
    q = DropOldestQueue(2)
    assert q.get(0.0) is None  # empty
    assert [q.put(i) for i in range(4)] == [None, None, 0, 1]
    assert q.dropped == 2 and len(q) == 2
    assert [q.get(0.0), q.get(0.0), q.get(0.0)] == [2, 3, None]


def test_a_waiting_get_wakes_on_put():
    q = DropOldestQueue(1)
    threading.Timer(0.05, q.put, args=("x",)).start()
    t0 = time.monotonic()
    assert q.get(5.0) == "x" and time.monotonic() - t0 < 2.0


def test_backoff_doubles_to_its_limit_and_resets():
    b = Backoff(0.5, 4.0)
    assert [b.next_delay_s() for _ in range(6)] == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    b.reset()
    assert b.next_delay_s() == 0.5
    with pytest.raises(ValueError):
        Backoff(2.0, 1.0)


def test_rate_meter_counts_events_in_its_window():
    meter = RateMeter(window_s=2.0)
    assert meter.rate(0.0) == 0.0  # nothing yet
    for k in range(51):
        meter.tick(10.0 + k * 0.04)  # 25 /s over 2 s
    assert meter.rate(12.0) == pytest.approx(25.0)
    assert meter.rate(30.0) == 0.0  # all expired


def test_latency_percentiles_match_numpy_over_the_kept_window():
    stats = LatencyStats(maxlen=100)
    assert stats.percentiles_ms() == (None, None)
    values = np.linspace(0.001, 0.200, 150)  # the first 50 fall out of the window
    for v in values:
        stats.add(float(v))
    p50, p99 = stats.percentiles_ms()
    assert p50 == pytest.approx(np.percentile(values[50:], 50) * 1000)
    assert p99 == pytest.approx(np.percentile(values[50:], 99) * 1000)
    assert stats.count == 150


def test_batch_writer_retries_a_failed_write_and_bounds_what_it_keeps():
    calls: list[list] = []
    failing = [True]

    def write(rows):
        if failing[0]:
            raise ConnectionError("database down at postgresql://u:secret@db/x")
        calls.append(list(rows))

    writer = BatchWriter(write, interval_s=0.01, max_pending=3, redact=lambda s: s.replace("secret", "***"))
    writer.add([(1,), (2,)])
    assert writer.flush() is False and writer.rows_pending == 2
    assert "***" in writer.last_error and "secret" not in writer.last_error
    writer.add([(3,), (4,)])  # 4 rows pending, 3 allowed: the oldest goes
    assert writer.rows_pending == 3 and writer.rows_discarded == 1
    failing[0] = False
    assert writer.flush() is True
    assert calls == [[(2,), (3,), (4,)]] and writer.rows_written == 3 and writer.last_error is None
    assert writer.flush() is True and calls == [[(2,), (3,), (4,)]]  # nothing pending: no call
