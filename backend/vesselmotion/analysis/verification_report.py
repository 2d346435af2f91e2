"""Static verification report: measured against known displacements (the study's Tables 1-6).

Input: :class:`StaticMeasurement` items, each one static pose of the vessel (or model)
with the known displacement of one or more DOFs from the reference pose. They come
either from motions files (:func:`static_displacement` of a recording held still in the
displaced pose, its motions relative to the reference pose) or from the engine's own
rendered test, ``vesselmotion bench verification`` (:func:`measurements_from_bench`).

Per known DOF (:func:`verification_rows`; m or deg):

- ``measured`` = the median of the record's measured frames over the window (the median,
  not the mean, so that a few bad frames do not move it); ``spread`` = their standard
  deviation;
- ``error = measured - known``; ``error_percent = 100 |error| / |known|``;
- ``crosstalk`` = the largest |value| among the other DOFs of that pose that are not
  known to have been moved (translations in m, rotations in deg);
- at **prototype** scale (a 1:N model's lengths x N; angles unchanged): known and error,
  and for translations ``meets_criterion = |error| <= criterion`` (default 0.1 m, the
  accuracy the study's application asks for). With no scale given the values are taken
  to be at full scale already.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..motion.series import DOFS, TRANSLATION_DOFS, MotionSeries
from .errors import AnalysisError

__all__ = ["PROTOTYPE_CRITERION_M", "StaticMeasurement", "VerificationRow", "static_displacement",
           "measurements_from_bench", "verification_rows", "verification_summary"]

#: Accuracy criterion on translations at prototype scale, m.
PROTOTYPE_CRITERION_M = 0.1


@dataclass(frozen=True)
class StaticMeasurement:
    """One static pose: its known displacements and what was measured.

    Attributes
    ----------
    label : str
        Where it comes from (file name and window, or the bench case).
    known : mapping of str -> float
        DOF -> known displacement from the reference pose, m or deg, non-zero.
    measured : ndarray (6,)
        surge, sway, heave [m], roll, pitch, yaw [deg]; NaN when not measured.
    spread : ndarray (6,)
        Standard deviation of the frames the value was taken from (NaN: one image).
    n_frames : int
    study_percent : mapping of str -> float, optional
        The source study's % error for this test, when it has one.
    """

    label: str
    known: Mapping[str, float]
    measured: np.ndarray
    spread: np.ndarray = field(default_factory=lambda: np.full(6, np.nan))
    n_frames: int = 1
    study_percent: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for dof, v in self.known.items():
            if dof not in DOFS:
                raise ValueError(f"{self.label}: unknown DOF {dof!r}; use {', '.join(DOFS)}")
            if not (math.isfinite(v) and v != 0):
                raise ValueError(f"{self.label}: the known {dof} displacement must be finite and non-zero "
                                 f"(a % error needs it), got {v}")
        if not self.known:
            raise ValueError(f"{self.label}: a static measurement needs at least one known displacement")
        object.__setattr__(self, "measured", np.asarray(self.measured, dtype=float).reshape(6))
        object.__setattr__(self, "spread", np.asarray(self.spread, dtype=float).reshape(6))


@dataclass(frozen=True)
class VerificationRow:
    """One known DOF of one static pose (module docstring); m or deg, prototype values in m or deg."""

    label: str
    dof: str
    known: float
    measured: float
    spread: float
    error: float
    error_percent: float
    crosstalk_m: float
    crosstalk_deg: float
    known_prototype: float
    error_prototype: float
    meets_criterion: bool | None
    study_percent: float | None = None

    @property
    def is_rotation(self) -> bool:
        return self.dof not in TRANSLATION_DOFS


def static_displacement(series: MotionSeries, start_s: float | None = None,
                        end_s: float | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """``(median (6,), std (6,), n_frames)`` of the measured frames with ``start_s <= t <= end_s``.

    Raises
    ------
    AnalysisError
        When no frame in the window was measured.
    """
    sel = series.ok.copy()
    if start_s is not None:
        sel &= series.t_s >= start_s
    if end_s is not None:
        sel &= series.t_s <= end_s
    values = series.motions[sel]
    n = int(np.count_nonzero(np.any(np.isfinite(values), axis=1)))
    if n == 0:
        window = f" between {start_s if start_s is not None else 'the start'} and {end_s if end_s is not None else 'the end'} s"
        raise AnalysisError(f"no measured frame{window}; check the window or the recording")
    median, std = np.full(6, np.nan), np.full(6, np.nan)
    for k in range(6):
        col = values[:, k][np.isfinite(values[:, k])]
        if col.size:
            median[k], std[k] = np.median(col), np.std(col)
    return median, std, n


def measurements_from_bench(case_results: Iterable) -> list[StaticMeasurement]:
    """Static measurements from ``vesselmotion bench verification`` results (its ``CaseResult`` objects).

    Duck-typed (``r.case.dof``, ``r.case.true_value``, ``r.case.study_percent``,
    ``r.measured``) so that this pure module need not import the benchmark; a failed case
    (``measured`` None) becomes a row of NaN measurements.
    """
    out = []
    for r in case_results:
        case = r.case
        measured = np.full(6, np.nan) if r.measured is None else np.asarray(r.measured, dtype=float)
        study = {} if case.study_percent is None else {case.dof: float(case.study_percent)}
        label = f"bench {case.dof} {case.true_value:+g}" + ("" if r.measured is not None else f" ({r.status})")
        out.append(StaticMeasurement(label, {case.dof: float(case.true_value)}, measured, study_percent=study))
    return out


def _crosstalk(m: StaticMeasurement) -> tuple[float, float]:
    others = np.abs(m.measured.copy())
    for dof in m.known:
        others[DOFS.index(dof)] = np.nan
    t, r = others[:3], others[3:]
    big = lambda a: float(np.nanmax(a)) if np.any(np.isfinite(a)) else math.nan  # noqa: E731
    return big(t), big(r)


def verification_rows(measurements: Iterable[StaticMeasurement], scale: float | None = None,
                      criterion_prototype_m: float = PROTOTYPE_CRITERION_M) -> list[VerificationRow]:
    """The report's rows (module docstring), sorted by DOF then |known|.

    Parameters
    ----------
    measurements : iterable of StaticMeasurement
    scale : float, optional
        N of a 1:N model (prototype lengths = model lengths x N); None: full scale.
    criterion_prototype_m : float
        Translation accuracy criterion at prototype scale, m.
    """
    n = 1.0 if scale is None else float(scale)
    if not (math.isfinite(n) and n > 0):
        raise AnalysisError(f"scale must be N > 0 of a 1:N model, got {scale!r}")
    rows = []
    for m in measurements:
        xt_m, xt_deg = _crosstalk(m)
        for dof, known in m.known.items():
            k = DOFS.index(dof)
            err = float(m.measured[k] - known)
            factor = n if dof in TRANSLATION_DOFS else 1.0
            meets = None if dof not in TRANSLATION_DOFS or not math.isfinite(err) else \
                bool(abs(err) * factor <= criterion_prototype_m)
            rows.append(VerificationRow(m.label, dof, float(known), float(m.measured[k]), float(m.spread[k]), err,
                                        100.0 * abs(err) / abs(known), xt_m, xt_deg, known * factor, err * factor,
                                        meets, m.study_percent.get(dof)))
    rows.sort(key=lambda r: (DOFS.index(r.dof), abs(r.known)))
    return rows


def verification_summary(rows: Iterable[VerificationRow]) -> dict[str, dict]:
    """Per DOF: tests, failed (no measurement), worst |error|, worst and mean % error, criterion met in how many."""
    out: dict[str, dict] = {}
    for dof in DOFS:
        mine = [r for r in rows if r.dof == dof]
        if not mine:
            continue
        ok = [r for r in mine if math.isfinite(r.error)]
        judged = [r for r in ok if r.meets_criterion is not None]
        out[dof] = {
            "tests": len(mine), "failed": len(mine) - len(ok),
            "max_abs_error": max((abs(r.error) for r in ok), default=None),
            "max_error_percent": max((r.error_percent for r in ok), default=None),
            "mean_error_percent": float(np.mean([r.error_percent for r in ok])) if ok else None,
            "criterion_met": (sum(bool(r.meets_criterion) for r in judged) if judged else None),
        }
    return out
