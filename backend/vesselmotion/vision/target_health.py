"""Target health: is every target of a vessel still where the vessel file says it is?

A vessel's targets are solved together as one rigid body (:mod:`~vesselmotion.vision.joint`).
When one of them comes loose or is bumped on deck, the joint solve absorbs part of its
shift into the vessel's pose: the motions move by a fraction of the bump, silently, and the
frame's reprojection error barely changes. This module compares the targets **with each
other**, pair by pair, and flags the one that moved.

Per frame (:meth:`TargetHealthMonitor.update`), with the joint pose ``p`` (OpenCV rotation
vector and translation, camera from vessel) and the Jacobian of every used point's
projection at ``p`` (:func:`own_pose_steps`):

- each target ``k`` with ``min_points`` points gets its **own pose** ``p + s_k``: one
  weighted Gauss-Newton step from ``p`` on its points alone (at the joint optimum the own
  poses are a fraction of a pixel away, where one step is exact to second order);
- for a rigid vessel every own pose estimates the same vessel pose, so for each pair of
  targets ``d_ab = s_a - s_b`` is a constant (the pair's share of systematic errors:
  calibration, declared positions) plus measurement noise. A target that moved on deck
  changes ``d`` of every pair it belongs to, and of no other pair.

The test:

1. **Baseline**: over the first ``baseline_frames`` measured frames, each pair's median
   ``d`` and its covariance (6 x 6: it carries the pair's geometry, e.g. a small cube's
   poorly determined depth, and its slow, motion-dependent wander).
2. **Change**: each frame, the mean ``m`` of the pair's last ``window_frames`` values of
   ``d`` minus the baseline, as ``z = window_frames * m^T C^-1 m``. A pair whose
   ``z > change_z`` has changed. (``z`` is chi-square with 6 degrees of freedom for white
   noise; the default threshold is far above that because the noise of real video is
   correlated in time: on the seven benchmark clips of ``vesselmotion bench accuracy`` the
   largest ``z`` of an untouched vessel reached half of it, once, on the 720p clip.)
3. **Which target**: with three or more measured targets, each hypothesis "target ``k``
   moved" is fitted (one move of ``k`` explaining every pair with ``k``, no change in the
   pairs without it; :meth:`TargetHealthMonitor._culprit`). The target is flagged ``loose``
   when its hypothesis leaves less than ``change_z`` unexplained and beats every other by
   at least ``change_z / 2``. It is then left out of the solve (``exclude``) and stays out until the tracker is
   initialised again (the operator fixes the target and reprocesses). When the change cannot
   be pinned on one target (two targets only, or a change too small for the noisier pairs
   to show), the targets of the changed pairs are reported ``disagree``: the motions are
   then suspect and say so, but nothing is excluded on a guess.

Delay: a large bump is flagged within a few frames, a small one once the window's mean has
moved far enough (at most about ``window_frames`` frames for one the test can see at all);
the frames in between carry the part of the bump that the joint solve absorbed. What the
test sees on the benchmark scene is printed by ``vesselmotion bench accuracy`` (bump rows).
"""


from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import CameraModel

__all__ = ["HealthConfig", "HealthEvent", "TargetHealthMonitor", "own_pose_steps"]


@dataclass(frozen=True)
class HealthConfig:
    """How target health is judged (see the module's docstring).

    Attributes
    ----------
    enabled : bool
        Watch the targets at all (needs at least two targets with ``min_points`` each).
    baseline_frames : int
        Measured frames whose statistics are each pair's baseline (4 s at 25 fps: long
        enough to see the slow wander that the vessel's own motion causes).
    window_frames : int
        Frames averaged for the test (2 s at 25 fps).
    change_z : float
        Threshold of a pair's change statistic ``z``.
    min_points : int
        Fewest points of a target for its own pose.
    exclude : bool
        Solve without a target flagged ``loose`` from then on.
    """

    enabled: bool = True
    baseline_frames: int = 100
    window_frames: int = 50
    change_z: float = 600.0
    min_points: int = 4
    exclude: bool = True

    def __post_init__(self) -> None:
        if self.baseline_frames < 20 or self.window_frames < 1:
            raise ValueError("baseline_frames must be >= 20 and window_frames >= 1")
        if not self.change_z > 0:
            raise ValueError("change_z must be > 0")
        if self.min_points < 3:
            raise ValueError("min_points must be >= 3")


@dataclass(frozen=True)
class HealthEvent:
    """Targets found out of place in a frame.

    ``state`` is ``loose`` (``targets`` holds the one that moved; it is excluded when the
    monitor excludes) or ``disagree`` (``targets`` are those of the changed pairs, which one
    moved is not known). ``z`` is the largest pair statistic. ``began_updates_ago``: where the
    change most likely began, counted in the monitor's updates (measured frames) before the
    one that raised the event (0: in it); a recording can mark those frames too
    (:func:`vesselmotion.ingest.pipeline.mark_before_health_events`).
    """

    state: str
    targets: tuple[str, ...]
    z: float
    began_updates_ago: int = 0

    def describe(self) -> str:
        if self.state == "loose":
            return (f"target {self.targets[0]!r} moved against the other targets (change z = {self.z:.0f}); "
                    "it is no longer used: fix it and process again")
        return (f"targets {', '.join(map(repr, self.targets))} moved against each other (change z = "
                f"{self.z:.0f}) and which one moved cannot be told (yet): frames are marked "
                "targets_disagree while it lasts")


def own_pose_steps(camera: CameraModel, R, t, X_m, uv_px, sigma_px, target_of, min_points: int = 4,
                   rest: bool = False) -> tuple[dict, dict]:
    """Each target's own pose as a Gauss-Newton step from the joint pose ``(R, t)``.

    Parameters
    ----------
    X_m : (N, 3) points in vessel axes; uv_px : (N, 2) their measurements, raw pixels;
    sigma_px : (N,) their standard deviations; target_of : (N,) the target of each point.

    Returns
    -------
    dict of str -> ndarray (6,)
        Step (rotation vector increment, translation increment; OpenCV's parametrisation of
        camera-from-vessel) for every target with at least ``min_points`` points.
    dict of str -> ndarray (6,)
        With ``rest`` (else empty): the same step on all the *other* points (the pose the
        solve would give without the target), for every target whose rest has
        ``min_points`` points.
    """
    X = np.ascontiguousarray(X_m, dtype=float).reshape(-1, 3)
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    w = np.repeat(1.0 / np.maximum(np.asarray(sigma_px, dtype=float).reshape(-1), 1e-4), 2)
    names = np.asarray(target_of)
    rvec = cv2.Rodrigues(np.asarray(R, dtype=float))[0].reshape(3)
    tvec = np.asarray(t, dtype=float).reshape(3)
    proj, J = cv2.projectPoints(X, rvec, tvec, camera.camera_matrix, camera.dist_coeffs)
    r = (proj.reshape(-1, 2) - uv).reshape(-1) * w
    A = J[:, :6] * w[:, None]
    # Normal equations per target (6 x 6 each); the rest's are the total's minus the target's.
    AtA = A[:, :, None] * A[:, None, :]
    Atr = A * r[:, None]
    all_N, all_b = AtA.sum(axis=0), Atr.sum(axis=0)
    out, out_rest = {}, {}
    for name in dict.fromkeys(names.tolist()):
        own = names == name
        rows = np.repeat(own, 2)
        N_own, b_own = AtA[rows].sum(axis=0), Atr[rows].sum(axis=0)
        parts = [(own.sum(), N_own, b_own, out)]
        if rest:
            parts.append(((~own).sum(), all_N - N_own, all_b - b_own, out_rest))
        for count, N, bvec, into in parts:
            if count < min_points:
                continue
            try:
                L = np.linalg.cholesky(N)
            except np.linalg.LinAlgError:
                continue  # the points do not determine a pose (degenerate)
            if np.diag(L).min() < 1e-6 * np.diag(L).max():
                continue
            into[str(name)] = -np.linalg.solve(L.T, np.linalg.solve(L, bvec))
    return out, out_rest


def _pose_T(rvec, tvec) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3))[0]
    T[:3, 3] = np.asarray(tvec, dtype=float).reshape(3)
    return T


class _Handover:
    """Mean transform from the pose without a target to the pose with all: ``inv(T_rest) T_all``."""

    def __init__(self) -> None:
        self.n = 0
        self.rot = np.zeros(3)
        self.tr = np.zeros(3)

    def add(self, T_all: np.ndarray, T_rest: np.ndarray) -> None:
        D = np.linalg.inv(T_rest) @ T_all
        self.rot += cv2.Rodrigues(D[:3, :3])[0].reshape(3)
        self.tr += D[:3, 3]
        self.n += 1

    def transform(self) -> np.ndarray:
        return _pose_T(self.rot / self.n, self.tr / self.n) if self.n else np.eye(4)


@dataclass
class _Pair:
    samples: list = field(default_factory=list)
    centre: np.ndarray | None = None
    inv_cov: np.ndarray | None = None
    window: deque = field(default_factory=deque)
    z: float = 0.0


class TargetHealthMonitor:
    """Pairwise consistency of a vessel's targets, frame after frame.

    Call :meth:`update` once per measured frame with the joint pose and the points it used;
    :attr:`excluded` names the targets to leave out of the next solves, :attr:`events` every
    event so far as ``(update number, event)``.

    Hand-over: the pose solved without a target carries a slightly different systematic
    error than the pose with all (each target's share of calibration and declaration
    errors), which would show as a step in the motions when a target is left out. While
    the targets agree, the monitor learns, for each target, the mean transform from the
    pose without it to the pose with all (over ``baseline_frames`` frames); when it excludes
    a target, :attr:`correction` takes that transform on, and the pose to report is
    ``T_solved @ correction`` (:meth:`corrected`).
    """

    def __init__(self, config: HealthConfig | None = None) -> None:
        self.config = config or HealthConfig()
        self.excluded: set[str] = set()
        self.events: list[tuple[int, HealthEvent]] = []
        self.correction = np.eye(4)
        self._pairs: dict[tuple[str, str], _Pair] = {}
        self._handover: dict[str, _Handover] = {}
        self._disagree: tuple[str, ...] = ()
        self._updates = 0

    def reset(self) -> None:
        """Forget everything (a new seed: the targets may have been fixed)."""
        self.excluded.clear()
        self._pairs.clear()
        self._handover.clear()
        self.correction = np.eye(4)
        self._disagree = ()

    def corrected(self, T_cam_from_vessel: np.ndarray) -> np.ndarray:
        """The pose to report for a pose solved on the targets still in use."""
        return T_cam_from_vessel if not self.excluded else T_cam_from_vessel @ self.correction

    def update(self, camera: CameraModel, R, t, points) -> tuple[dict[str, str], HealthEvent | None]:
        """Judge one frame; ``points`` are the PointObs the joint pose used.

        Returns each target's state this frame (``learning``, ``ok``, ``loose``, ``disagree``,
        ``unmeasured``, ``excluded``) and the event first raised in this frame, if any.
        """
        cfg = self.config
        self._updates += 1
        states = {name: "excluded" for name in self.excluded}
        names = [o.target for o in points]
        if not cfg.enabled:
            return states, None
        # The pose without each target is needed only while the hand-over is being learnt.
        learn = any(h.n < cfg.baseline_frames for h in self._handover.values()) or \
            not set(names) <= set(self._handover)
        steps, rest = own_pose_steps(camera, R, t, [o.xyz_m for o in points], [o.xy_px for o in points],
                                     [o.sigma_px for o in points], names, cfg.min_points, rest=learn)
        for name in set(names) - set(steps):
            states[name] = "unmeasured"
        measured = sorted(steps)
        if len(measured) < 2:
            states.update({n: "unmeasured" for n in measured})
            return states, None
        learning, changed = set(), {}
        for a, b in itertools.combinations(measured, 2):
            pair = self._pairs.setdefault((a, b), _Pair())
            d = steps[a] - steps[b]
            if pair.centre is None:
                pair.samples.append(d)
                if len(pair.samples) >= cfg.baseline_frames:
                    self._learn(pair)
                learning.update((a, b))
                continue
            pair.window.append(d)
            while len(pair.window) > cfg.window_frames:
                pair.window.popleft()
            m = np.mean(pair.window, axis=0) - pair.centre
            pair.z = float(len(pair.window) * m @ pair.inv_cov @ m)
            if len(pair.window) == cfg.window_frames and pair.z > cfg.change_z:
                changed[(a, b)] = pair.z
        for n in measured:
            states[n] = "learning" if n in learning else "ok"
        if not changed and not self._disagree:
            rvec = cv2.Rodrigues(np.asarray(R, dtype=float))[0].reshape(3)
            T_all = _pose_T(rvec, t)
            for n, step in rest.items():
                h = self._handover.setdefault(n, _Handover())
                if h.n < cfg.baseline_frames:
                    h.add(T_all, _pose_T(rvec + step[:3], np.asarray(t, dtype=float) + step[3:]))
        return states, self._decide(measured, changed, states)

    def _learn(self, pair: _Pair) -> None:
        B = np.array(pair.samples)
        pair.centre = np.median(B, axis=0)
        C = np.cov(B.T)
        # A little ridge keeps a (near-)degenerate direction from making z explode.
        C = C + np.eye(6) * 1e-9 * max(float(np.trace(C)), 1e-30)
        pair.inv_cov = np.linalg.inv(C)
        pair.samples = []

    def _decide(self, measured: list[str], changed: dict, states: dict) -> HealthEvent | None:
        if not changed:
            return None
        cfg = self.config
        z_max = max(changed.values())
        culprit = self._culprit(measured) if len(measured) >= 3 else None
        if culprit is not None:
            states[culprit] = "loose"
            event = HealthEvent("loose", (culprit,), z_max, self._onset(changed))
            self.events.append((self._updates, event))
            if cfg.exclude:
                self.excluded.add(culprit)
                for p in [p for p in self._pairs if culprit in p]:
                    del self._pairs[p]
                handover = self._handover.get(culprit)
                if handover is not None:
                    self.correction = handover.transform() @ self.correction
                # The hand-over to the next exclusion is learnt afresh on the targets left.
                self._handover.clear()
            self._disagree = ()
            return event
        involved = tuple(sorted({n for p in changed for n in p}))
        for n in involved:
            states[n] = "disagree"
        if involved == self._disagree:
            return None
        self._disagree = involved
        event = HealthEvent("disagree", involved, z_max, self._onset(changed))
        self.events.append((self._updates, event))
        return event

    def _onset(self, changed: dict) -> int:
        """Updates back to where the change of the most changed pair began (a mean shift's
        maximum-likelihood change point within the window: the split whose later part departs
        most from the baseline, ``(n - j) m_j^T C^-1 m_j``)."""
        pair = self._pairs[max(changed, key=changed.get)]
        D = np.array(pair.window) - pair.centre
        n = len(D)
        tail = np.cumsum(D[::-1], axis=0)[::-1]  # tail[j] = sum of D[j:]
        counts = np.arange(n, 0, -1)[:, None]
        m = tail / counts
        score = counts[:, 0] * np.einsum("ij,jk,ik->i", m, pair.inv_cov, m)
        j = int(np.argmax(score))
        return n - 1 - j

    def _culprit(self, measured: list[str]) -> str | None:
        """The one target whose move explains the pairs' changes, by generalised likelihood.

        Hypothesis ``k``: target ``k`` moved by some ``delta`` (its own pose's step), so every
        pair with ``k`` changed by ``+-delta`` and no other pair changed. ``delta`` is fitted to
        the pairs with ``k`` (weighted by their covariances); the residual is what the
        hypothesis leaves unexplained, in the units of ``z``. The best hypothesis wins when it
        explains the changes (residual below ``change_z``) and beats the next one by at
        least ``change_z / 2``; otherwise the move cannot be pinned on one target.
        """
        cfg = self.config
        pairs = [p for p in itertools.combinations(measured, 2) if self._pairs.get(p) is not None
                 and self._pairs[p].inv_cov is not None and len(self._pairs[p].window) == cfg.window_frames]
        if not pairs:
            return None
        n = cfg.window_frames
        means = {p: np.mean(self._pairs[p].window, axis=0) - self._pairs[p].centre for p in pairs}
        residual = {}
        for k in measured:
            own = [p for p in pairs if k in p]
            if not own:
                continue
            H = sum(n * self._pairs[p].inv_cov for p in own)
            g = sum(n * self._pairs[p].inv_cov @ (means[p] if p[0] == k else -means[p]) for p in own)
            delta = np.linalg.solve(H, g)
            left = 0.0
            for p in pairs:
                m = means[p] - ((delta if p[0] == k else -delta) if k in p else 0.0)
                left += float(n * m @ self._pairs[p].inv_cov @ m)
            residual[k] = left
        if len(residual) < 2:
            return None
        ranked = sorted(residual, key=residual.get)
        best, second = ranked[0], ranked[1]
        if residual[best] < cfg.change_z and residual[second] - residual[best] >= cfg.change_z / 2:
            return best
        return None
