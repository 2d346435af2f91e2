"""Repeatability of a test condition: the resolution of each DOF from repeated runs.

Following the source study's Table 7, the **resolution** of a DOF is the mean, over every
pair of runs (i < j), of the RMSE between run j and run i after run j has been aligned
onto run i's clock (lag by cross-correlation, :mod:`.align`; no drift unless asked) and
interpolated linearly onto run i's measured frame times. The RMSE includes any offset
between the runs (each run's motions are relative to its own reference instant).

If every run is the same motion plus independent white noise of standard deviation
sigma, and the runs' frames coincide after alignment (whole-frame lags), the RMSE between
two runs is ``sqrt(2) * sigma``; ``noise_per_run = resolution / sqrt(2)`` is that sigma.
Identical runs give 0. When the lag is a fraction ``d`` of a frame, the linear
interpolation of run j averages two of its samples, which lowers its white noise to
``sigma * sqrt((1 - d)**2 + d**2)`` (down to 0.71 sigma at half a frame); the RMSE is then
``sigma * sqrt(1 + (1 - d)**2 + d**2)``. No correction is applied: differences between
real repeats are mostly slow (the test itself differs), and those interpolation keeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from ..motion.series import DOFS, MotionSeries
from .align import AlignOptions, ClockFit, fit_clock
from .compare import error_metrics
from .errors import AnalysisError
from .sampling import default_max_gap_s, interpolate_at, median_step_s

__all__ = ["PairResult", "Repeatability", "repeatability", "aligned_on_first"]


@dataclass(frozen=True)
class PairResult:
    """Run ``j`` against run ``i`` (indices into the runs): clock and RMSE per DOF (m, deg)."""

    i: int
    j: int
    clock: ClockFit
    rmse: dict[str, float]
    n: int


@dataclass(frozen=True)
class Repeatability:
    """Per-DOF resolution (mean pairwise RMSE), its spread and the pairs (module docstring)."""

    resolution: dict[str, float]
    spread: dict[str, float]
    pairs: tuple[PairResult, ...] = field(default_factory=tuple)

    @property
    def noise_per_run(self) -> dict[str, float]:
        return {d: v / math.sqrt(2.0) for d, v in self.resolution.items()}

    def to_dict(self) -> dict:
        clean = _clean
        return {"resolution": clean(self.resolution), "spread": clean(self.spread),
                "noise_per_run": clean(self.noise_per_run),
                "pairs": [{"i": p.i, "j": p.j, "clock": p.clock.to_dict(), "rmse": clean(p.rmse), "n": p.n}
                          for p in self.pairs]}


def _clean(d: dict) -> dict:
    return {k: (float(v) if math.isfinite(v) else None) for k, v in d.items()}


def _dofs_of(runs: list[MotionSeries], wanted) -> tuple[str, ...]:
    have = [d for d in DOFS if all(np.any(np.isfinite(r.dof(d)[r.ok])) for r in runs)]
    if wanted is not None:
        missing = [d for d in wanted if d not in have]
        if missing:
            raise AnalysisError(f"{', '.join(missing)} not measured in every run")
        have = [d for d in DOFS if d in wanted]
    if not have:
        raise AnalysisError("no DOF is measured in every run")
    return tuple(have)


def _pair(a: MotionSeries, b: MotionSeries, cols: list[int], align: AlignOptions) -> tuple[ClockFit, np.ndarray, np.ndarray]:
    """Run b's clock against run a's, and both runs at a's measured times (NaN where either lacks a value)."""
    ta, xa = a.t_s[a.ok], a.motions[a.ok]
    tb, xb = b.t_s[b.ok], b.motions[b.ok]
    clock = fit_clock(ta, xa[:, cols], tb, xb[:, cols], align)
    on_a = interpolate_at(tb, xb, clock.reference_time(ta), default_max_gap_s(median_step_s(tb)))
    return clock, xa, on_a


def repeatability(runs: list[MotionSeries], dofs: tuple[str, ...] | None = None,
                  align: AlignOptions = AlignOptions(estimate_drift=False)) -> Repeatability:
    """Resolution of each DOF from repeated runs (module docstring).

    Parameters
    ----------
    runs : list of MotionSeries
        At least two runs of the same condition, at the same scale.
    dofs : tuple of str, optional
        DOFs to assess (default: those measured in every run).
    align : AlignOptions
        How run j is aligned onto run i (default: lag only).

    Raises
    ------
    AnalysisError
        With fewer than two runs, or runs that cannot be aligned.
    """
    if len(runs) < 2:
        raise AnalysisError(f"repeatability needs at least 2 runs, got {len(runs)}")
    names = _dofs_of(runs, dofs)
    cols = [DOFS.index(d) for d in names]
    pairs = []
    for i, j in combinations(range(len(runs)), 2):
        clock, xa, xb = _pair(runs[i], runs[j], cols, align)
        metrics = {d: error_metrics(xa[:, k], xb[:, k], d) for d, k in zip(names, cols)}
        n = min(m.n for m in metrics.values())
        pairs.append(PairResult(i, j, clock, {d: m.rmse for d, m in metrics.items()}, n))
    resolution = {d: float(np.mean([p.rmse[d] for p in pairs])) for d in names}
    spread = {d: float(np.std([p.rmse[d] for p in pairs])) for d in names}
    return Repeatability(resolution, spread, tuple(pairs))


def aligned_on_first(runs: list[MotionSeries], result: Repeatability) -> list[np.ndarray]:
    """Each run's times on the first run's clock (for overlays): run 0 as it is, run j by pair (0, j)."""
    out = [runs[0].t_s]
    for p in result.pairs:
        if p.i == 0:
            out.append(np.asarray(p.clock.measured_time(runs[p.j].t_s)))
    return out
