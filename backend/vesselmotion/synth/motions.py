"""Ground-truth six-degree-of-freedom motions of a synthetic vessel: sums of sines.

Each motion is ``x(t) = sum_k A_k (sin(2 pi t / T_k + phi_k) - sin(phi_k))``: it starts at
exactly zero at t = 0, so frame 0 is the reference pose and earth axes equal vessel axes
there (../shared/formats.md). Units: surge, sway, heave in metres (CoG displacement along
earth axes), roll, pitch, yaw in degrees (ZYX Tait-Bryan angles).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..motion.poses import poses_from_motions
from ..motion.series import DOFS, MotionSeries

__all__ = ["SineMotion", "MotionRanges", "random_motion", "T_earth_from_vessel", "truth_series",
           "read_poses_csv"]


@dataclass(frozen=True)
class SineMotion:
    """Sums of sines per degree of freedom.

    Attributes
    ----------
    amplitudes : ndarray (6, K)
        Amplitude of each component: m for surge, sway, heave; deg for roll, pitch, yaw.
    periods_s : ndarray (6, K)
        Periods, seconds (> 0).
    phases_rad : ndarray (6, K)
        Phases, radians.
    """

    amplitudes: np.ndarray
    periods_s: np.ndarray
    phases_rad: np.ndarray

    def __post_init__(self) -> None:
        arrs = [np.asarray(a, dtype=float) for a in (self.amplitudes, self.periods_s, self.phases_rad)]
        if arrs[0].ndim != 2 or arrs[0].shape[0] != 6 or any(a.shape != arrs[0].shape for a in arrs):
            raise ValueError("amplitudes, periods_s and phases_rad must all have shape (6, K), got "
                             f"{[a.shape for a in arrs]}")
        if np.any(arrs[1] <= 0):
            raise ValueError("periods_s must all be > 0")
        for name, a in zip(("amplitudes", "periods_s", "phases_rad"), arrs):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def at(self, t_s) -> np.ndarray:
        """Motions (N, 6) at times ``t_s`` (N,), s: surge, sway, heave [m], roll, pitch, yaw [deg]."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        arg = 2 * np.pi * t[:, None, None] / self.periods_s[None] + self.phases_rad[None]
        return np.sum(self.amplitudes[None] * (np.sin(arg) - np.sin(self.phases_rad)[None]), axis=2)


@dataclass(frozen=True)
class MotionRanges:
    """Where random motions are drawn from (model scale).

    ``amplitude[dof]`` is the range of the main component's amplitude (m or deg); the other
    components get 20-50 % of it. The main component of surge, sway and yaw is a slow
    drift on the moorings (``slow_period_s``); everything else is wave-frequency
    (``wave_period_s``).
    """

    amplitude: tuple[tuple[float, float], ...] = (
        (0.010, 0.030), (0.005, 0.020), (0.003, 0.010), (0.8, 2.0), (0.5, 1.5), (0.5, 1.5),
    )
    slow_period_s: tuple[float, float] = (6.0, 12.0)
    wave_period_s: tuple[float, float] = (1.0, 3.0)
    n_components: int = 3

    def __post_init__(self) -> None:
        if len(self.amplitude) != 6 or self.n_components < 1:
            raise ValueError("amplitude needs 6 (low, high) ranges and n_components >= 1")


_SLOW_DOFS = ("surge", "sway", "yaw")


def random_motion(seed: int, ranges: MotionRanges = MotionRanges()) -> SineMotion:
    """A reproducible random :class:`SineMotion` drawn from ``ranges`` with ``seed``."""
    rng = np.random.default_rng([int(seed), 0x5EA])
    k = ranges.n_components
    amp = np.empty((6, k))
    per = np.empty((6, k))
    for i, dof in enumerate(DOFS):
        lo, hi = ranges.amplitude[i]
        amp[i, 0] = rng.uniform(lo, hi)
        amp[i, 1:] = amp[i, 0] * rng.uniform(0.2, 0.5, k - 1)
        per[i] = rng.uniform(*ranges.wave_period_s, k)
        if dof in _SLOW_DOFS:
            per[i, 0] = rng.uniform(*ranges.slow_period_s)
    phase = rng.uniform(0, 2 * np.pi, (6, k))
    return SineMotion(amp, per, phase)


def T_earth_from_vessel(motions) -> np.ndarray:
    """Vessel poses (N, 4, 4) in earth axes from motions (N, 6) in m and deg."""
    return poses_from_motions(motions)


def truth_series(t_s, frame, motions, n_points, meta: dict | None = None) -> MotionSeries:
    """The ground truth as a :class:`MotionSeries`: status ok and rms_px 0 in every frame."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    return MotionSeries(t_s=t, frame=np.asarray(frame), motions=np.asarray(motions, dtype=float),
                        rms_px=np.zeros(t.shape[0]), n_points=np.asarray(n_points),
                        status=("ok",) * t.shape[0], meta=dict(meta or {}))


def read_poses_csv(path) -> np.ndarray:
    """Vessel poses (N, 6) from a CSV with a header naming surge, sway, heave, roll, pitch, yaw.

    Units m and deg; other columns are ignored and ``#`` lines skipped, so a motions file
    (truth.csv) is a valid poses file. Raises FormatError naming the bad line and column.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise FormatError(source, "", f"a readable UTF-8 CSV file ({err})") from None
    rows = [(n, r) for n, r in enumerate(csv.reader(text.splitlines()), start=1)
            if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise FormatError(source, "", "a header line naming " + ", ".join(DOFS))
    header = [h.strip() for h in rows[0][1]]
    missing = [d for d in DOFS if d not in header]
    if missing:
        raise FormatError(source, "header", f"columns {', '.join(DOFS)}; missing {', '.join(missing)}")
    cols = [header.index(d) for d in DOFS]
    poses = []
    for lineno, row in rows[1:]:
        try:
            poses.append([float(row[c]) for c in cols])
        except (IndexError, ValueError):
            raise FormatError(source, f"line {lineno}", "six numbers (m, m, m, deg, deg, deg) under "
                              "surge, sway, heave, roll, pitch, yaw") from None
    if not poses or not np.all(np.isfinite(poses)):
        raise FormatError(source, "", "at least one pose of six finite numbers")
    return np.array(poses)
