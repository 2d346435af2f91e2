"""Optional temporal smoothing of the six motions: a Rauch-Tung-Striebel (RTS) smoother.

Each DOF is smoothed on its own with a constant-velocity Kalman filter (state: value and
rate; white-noise acceleration) run forwards, then the RTS pass backwards. The raw series is
never replaced: smoothing returns a new series (the CLI writes it to a second file).

Bandwidth. For a white-noise-acceleration signal observed in white noise, the steady-state
smoother is the Wiener smoother, a zero-phase low-pass with amplitude gain

    H(f) = 1 / (1 + (f / f_c)^4),   f_c = (q / (r * dt))^(1/4) / (2 pi)

where q is the acceleration noise density, r the measurement variance and dt the sampling
interval. This module is parametrised by f_c directly (``cutoff_hz``): q is set to
``r * dt * (2 pi f_c)^4``. At f = f_c the gain is 0.5; at f_c / 3 it is 0.988; at f_c / 5,
0.998. To leave a band unattenuated (< 1 %), put f_c at least 3.2 times above its highest
frequency. Example at model scale 1:100 (times x sqrt(100) = 10): wind waves of 5-20 s
prototype are 0.5-2 s model, i.e. up to 2 Hz; long waves (30-300 s prototype) are far below.
The default ``cutoff_hz = 6.5`` (model-scale data at 25 frames/s) therefore keeps both bands
within 1 % and removes the frame-to-frame measurement noise above ~6 Hz. Give
``cutoff_hz`` for other scales: f_c >= 3.2 x (highest wave frequency at the data's scale).

Gaps (NaN rows) are bridged by the filter's prediction for the state, but the smoothed
series keeps them as gaps: nothing is invented where nothing was measured.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .series import MotionSeries

__all__ = ["SmootherConfig", "rts_smooth", "smooth_series", "gain_at"]


@dataclass(frozen=True)
class SmootherConfig:
    """Smoother settings.

    Attributes
    ----------
    cutoff_hz : float
        Frequency at which the amplitude gain is 0.5 (see the module docstring), Hz at the
        scale of the data.
    """

    cutoff_hz: float = 6.5

    def __post_init__(self) -> None:
        if not self.cutoff_hz > 0:
            raise ValueError(f"cutoff_hz must be > 0, got {self.cutoff_hz}")


def gain_at(f_hz, cutoff_hz: float):
    """Theoretical amplitude gain of the smoother at frequency ``f_hz``."""
    return 1.0 / (1.0 + (np.asarray(f_hz, dtype=float) / cutoff_hz) ** 4)


def rts_smooth(t_s, y, cutoff_hz: float) -> np.ndarray:
    """Smooth one signal ``y`` (N,) sampled at times ``t_s`` (N,); NaN = missing.

    The measurement variance is estimated from the data (robustly, from second differences),
    which only scales q and r together: the bandwidth depends on ``cutoff_hz`` alone.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    z = np.asarray(y, dtype=float).reshape(-1)
    n = z.shape[0]
    ok = np.isfinite(z)
    if n == 0 or ok.sum() < 3:
        return z.copy()
    dt = float(np.median(np.diff(t[ok]))) if ok.sum() > 1 else 1.0
    d2 = np.diff(z[ok], 2)
    r = max(float(np.median(np.abs(d2)) / 0.6745) ** 2 / 6.0, 1e-24)
    q = r * dt * (2 * np.pi * cutoff_hz) ** 4
    xs, Ps, xp, Pp, F = _forward(t, z, ok, r, q)
    out = np.full(n, np.nan)
    x_s, P_s = xs[-1], Ps[-1]
    out[-1] = x_s[0]
    for k in range(n - 2, -1, -1):
        C = Ps[k] @ F[k + 1].T @ np.linalg.inv(Pp[k + 1])
        x_s = xs[k] + C @ (x_s - xp[k + 1])
        P_s = Ps[k] + C @ (P_s - Pp[k + 1]) @ C.T
        out[k] = x_s[0]
    out[~ok] = np.nan
    return out


def _forward(t, z, ok, r, q):
    """Kalman filter pass; returns filtered and predicted states/covariances and transitions."""
    n = z.shape[0]
    first = int(np.argmax(ok))
    x = np.array([z[first], 0.0])
    P = np.diag([r, 1e6 * r])
    xs, Ps, xp, Pp, Fs = (np.zeros((n, 2)), np.zeros((n, 2, 2)), np.zeros((n, 2)), np.zeros((n, 2, 2)),
                          np.zeros((n, 2, 2)))
    H = np.array([1.0, 0.0])
    for k in range(n):
        h = float(t[k] - t[k - 1]) if k else 0.0
        F = np.array([[1.0, h], [0.0, 1.0]])
        Q = q * np.array([[h**3 / 3, h**2 / 2], [h**2 / 2, h]])
        x, P = F @ x, F @ P @ F.T + Q
        xp[k], Pp[k], Fs[k] = x, P, F
        if ok[k]:
            s = float(H @ P @ H) + r
            K = (P @ H) / s
            x = x + K * (z[k] - x[0])
            P = P - np.outer(K, H @ P)
        xs[k], Ps[k] = x, P
    return xs, Ps, xp, Pp, Fs


def smooth_series(series: MotionSeries, config: SmootherConfig = SmootherConfig()) -> MotionSeries:
    """A smoothed copy of ``series`` (all six DOFs); ``meta["smoothing"]`` says how."""
    m = np.column_stack([rts_smooth(series.t_s, series.motions[:, k], config.cutoff_hz) for k in range(6)]) \
        if len(series) else series.motions
    meta = dict(series.meta)
    meta["smoothing"] = f"RTS constant-velocity, gain 0.5 at {config.cutoff_hz:g} Hz (raw series kept separately)"
    return replace(series, motions=m, meta=meta)
