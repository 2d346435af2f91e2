"""The plot downsampler and the block summaries against brute-force references (loops).

The references re-derive every figure one sample at a time from the definitions in the
module docstring: buckets are ``n_out // 4`` equal-time intervals (the last one closed),
a gap is a run of unmeasured rows or a step longer than ``max_step_s`` between measured
samples.
"""

from __future__ import annotations

import numpy as np
import pytest

from vesselmotion.analysis.downsample import (Spans, breaks_between, bucket_edges, gap_spans,
                                              merge_spans, select_indices, summarise_blocks)


def _record(n: int, seed: int, fps: float = 25.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fps
    t[n // 2:] += 7.3  # a hole without rows in the middle
    y = np.sin(2 * np.pi * t / 9.0) + 0.3 * rng.standard_normal(n)
    y[rng.integers(0, n, 5)] += rng.choice([-5.0, 5.0], 5)  # spikes that must survive
    return t, y


def _brute_buckets(t: np.ndarray, edges: np.ndarray) -> list[list[int]]:
    buckets: list[list[int]] = [[] for _ in range(len(edges) - 1)]
    for i, ti in enumerate(t):
        for k in range(len(edges) - 1):
            last = k == len(edges) - 2
            if edges[k] <= ti < edges[k + 1] or (last and ti == edges[k + 1]):
                buckets[k].append(i)
                break
    return buckets


@pytest.mark.parametrize(("n", "n_out", "seed"), [(5000, 200, 1), (12_345, 1000, 2),
                                                  (801, 40, 3), (20_000, 4, 4)])
def test_every_bucket_keeps_its_minimum_and_maximum_and_the_ends_are_kept(n, n_out, seed) -> None:
    t, y = _record(n, seed)
    chosen = select_indices(t, y, n_out)
    assert chosen.size <= n_out
    assert np.all(np.diff(chosen) > 0)
    assert chosen[0] == 0 and chosen[-1] == n - 1
    edges = np.linspace(t[0], t[-1], n_out // 4 + 1)
    kept = set(chosen.tolist())
    for members in _brute_buckets(t, edges):
        if not members:
            continue
        lo = min(members, key=lambda i: (y[i], i))
        hi = max(members, key=lambda i: (y[i], -i))
        assert lo in kept and hi in kept
    assert y[chosen].max() == y.max() and y[chosen].min() == y.min()


def test_aligned_buckets_keep_the_extremes_of_every_aligned_bucket() -> None:
    t, y = _record(6000, 5)
    chosen = select_indices(t, y, 120, align_s=10.0)
    edges = bucket_edges(t[0], t[-1], 30, 10.0)
    assert np.all(np.isclose(np.mod(edges[1:-1], 10.0), 0.0) | np.isclose(np.mod(edges[1:-1], 10.0), 10.0))
    kept = set(chosen.tolist())
    for members in _brute_buckets(t, edges):
        if members:
            assert min(members, key=lambda i: (y[i], i)) in kept
            assert max(members, key=lambda i: (y[i], -i)) in kept


@pytest.mark.parametrize("n", [0, 1, 3, 50])
def test_short_records_come_back_whole(n: int) -> None:
    t, y = np.arange(n) / 25.0, np.arange(n, dtype=float)
    assert select_indices(t, y, 50).tolist() == list(range(n))


def test_bad_arguments_are_refused_with_the_reason() -> None:
    with pytest.raises(ValueError, match="n_out must be >= 4"):
        select_indices(np.arange(10.0), np.arange(10.0), 3)
    with pytest.raises(ValueError, match="one length"):
        select_indices(np.arange(10.0), np.arange(9.0), 5)


def _brute_gaps(t: np.ndarray, valid: np.ndarray, max_step: float) -> list[tuple[float, float]]:
    out = []
    measured = [i for i in range(len(t)) if valid[i]]
    if not measured:
        return [(t[0], t[-1])] if len(t) else []
    if measured[0] > 0:
        out.append((t[0], t[measured[0]]))
    for a, b in zip(measured, measured[1:]):
        if b - a > 1 or t[b] - t[a] > max_step:
            out.append((t[a], t[b]))
    if measured[-1] < len(t) - 1:
        out.append((t[measured[-1]], t[-1]))
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_gaps_are_runs_without_measurement_and_long_steps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 3000
    t = np.cumsum(np.where(rng.random(n) < 0.01, 0.5, 0.04))
    valid = rng.random(n) > 0.02
    valid[:3] = False
    spans = gap_spans(t, valid, 0.12)
    assert list(zip(spans.start_s.tolist(), spans.end_s.tolist())) == _brute_gaps(t, valid, 0.12)


@pytest.mark.parametrize(("t", "valid", "expected"), [
    ([], [], []), ([0.0], [False], [(0.0, 0.0)]), ([0.0, 0.04], [True, True], []),
    ([0.0, 0.04, 0.08], [False, False, False], [(0.0, 0.08)]),
    ([0.0, 0.04, 0.08], [True, False, True], [(0.0, 0.08)]),
])
def test_gap_edge_cases(t, valid, expected) -> None:
    spans = gap_spans(np.array(t), np.array(valid, dtype=bool), 0.12)
    assert list(zip(spans.start_s.tolist(), spans.end_s.tolist())) == expected


def test_merged_spans_are_the_union_and_touching_ones_stay_apart() -> None:
    spans = Spans(np.array([5.0, 0.0, 1.0, 3.0, 4.0]), np.array([6.0, 2.0, 1.5, 4.0, 4.5]))
    merged = merge_spans(spans)
    # (0, 2) swallows (1, 1.5); (3, 4) and (4, 4.5) touch at 4, a measured instant.
    assert list(zip(merged.start_s, merged.end_s)) == [(0.0, 2.0), (3.0, 4.0), (4.0, 4.5),
                                                       (5.0, 6.0)]


def test_a_line_breaks_exactly_where_a_gap_lies_between_two_points() -> None:
    rng = np.random.default_rng(7)
    t = np.arange(2000) * 0.04
    valid = rng.random(t.size) > 0.01
    spans = merge_spans(gap_spans(t, valid, 0.12))
    points = np.sort(rng.choice(t[valid], 300, replace=False))
    breaks = breaks_between(points, spans)
    for k in range(points.size - 1):
        between = any(points[k] <= a and b <= points[k + 1]
                      for a, b in zip(spans.start_s, spans.end_s))
        assert breaks[k] == between, k
    assert breaks_between(points[:1], spans).size == 0


def test_a_gap_hull_breaks_the_line_on_both_sides_of_a_point_inside_it() -> None:
    hull = Spans(np.array([10.0]), np.array([20.0]))
    assert breaks_between(np.array([5.0, 15.0, 25.0, 30.0]), hull).tolist() == [True, True, False]


def test_block_summaries_equal_a_block_by_block_loop() -> None:
    rng = np.random.default_rng(11)
    n = 4000
    t = np.arange(n) * 0.04
    t[2500:] += 3.0  # 3-s hole: blocks 100..102 empty
    values = rng.standard_normal((n, 2))
    valid = rng.random(n) > 0.03
    values[~valid] = np.nan
    s = summarise_blocks(t, values, valid, 1.0, 0.12)
    ids = np.floor(t / 1.0).astype(int)
    assert s.block.tolist() == sorted(set(ids.tolist()))
    for k, b in enumerate(s.block):
        rows = np.flatnonzero(ids == b)
        assert s.n_rows[k] == rows.size and s.n_valid[k] == valid[rows].sum()
        assert (s.t_first_s[k], s.t_last_s[k]) == (t[rows[0]], t[rows[-1]])
        good = rows[valid[rows]]
        for j in range(2):
            i_lo = min(good, key=lambda i: (values[i, j], i))
            i_hi = max(good, key=lambda i: (values[i, j], -i))
            assert (s.minimum[k, j], s.t_min_s[k, j]) == (values[i_lo, j], t[i_lo])
            assert (s.maximum[k, j], s.t_max_s[k, j]) == (values[i_hi, j], t[i_hi])
        inner = [(a, c) for a, c in _brute_gaps(t[rows], valid[rows], 0.12)
                 if a in t[good] and c in t[good]]
        if inner:
            assert s.gap_start_s[k] == min(a for a, _ in inner)
            assert s.gap_end_s[k] == max(c for _, c in inner)
            assert s.gap_longest_s[k] == pytest.approx(max(c - a for a, c in inner))
        else:
            assert np.isnan(s.gap_start_s[k]) and np.isnan(s.gap_longest_s[k])


def test_a_block_without_measurement_has_no_extremes() -> None:
    t = np.arange(50) * 0.04
    valid = t >= 1.0
    values = np.where(valid, 1.0, np.nan)[:, None]
    s = summarise_blocks(t, values, valid, 1.0, 0.12)
    assert s.n_valid.tolist() == [0, 25]
    assert np.isnan(s.minimum[0, 0]) and np.isnan(s.valid_first_s[0])
    assert s.minimum[1, 0] == 1.0
    empty = summarise_blocks(np.empty(0), np.empty((0, 1)), np.empty(0, bool), 1.0, 0.12)
    assert empty.block.size == 0
