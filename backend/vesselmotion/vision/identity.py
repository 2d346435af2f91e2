"""Which of the vessel's cuboid targets each cube candidate is, and how it is labelled.

The labellings of every candidate (:func:`~.labelling.enumerate_labellings`) fit that cube
alone equally well; the vessel's declared target positions decide, by one joint rigid fit
per hypothesis (:func:`resolve_labelling`):

1. **Hypotheses**: each (cuboid target, candidate, labelling) is an anchor. Its pose (SQPnP
   + LM on its corners, vessel axes) predicts where the other cuboid targets are; each of
   those takes the free candidate and labelling nearest to its prediction. All labelled
   corners of all these targets are then solved together as one rigid body
   (:func:`~.pose.solve_pose`); corners far off the fit are dropped once (``outlier_px``),
   and a target that still spoils the fit is dropped and the rest solved again.
2. **Checks**: a hypothesis survives when its joint RMS is at most ``max_rms_px``, every
   labelled face faces the camera under the joint pose, and the camera stands on the
   declared ``viewing_side`` of the vessel (if one is given).
3. **Decision**: hypotheses explaining more targets win; among those with as many, the
   lowest RMS wins, provided the best *rival* - a hypothesis that puts some corner
   elsewhere, i.e. a different answer - has an RMS at least ``min_ratio`` times larger (the
   best RMS is floored at ``rms_floor_px``, the corners' own precision). Otherwise a
   :class:`~vesselmotion.errors.TrackingError` says the labelling is ambiguous and which
   ``viewing_side`` would decide: nothing is guessed.

Symmetries no fit can break: one cube alone fits its 4 yaws identically; two identical,
axis-aligned cubes standing at one height (the study's set-up) also fit a half turn of the
vessel about the vertical through their midpoint, which swaps them and puts the camera on
the opposite side. Both need ``viewing_side`` (one word suffices for the second), a third
target off that symmetry, or a seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PoseError, TrackingError
from ..targets import Target
from .camera import CameraModel
from .cuboid import cuboid_view
from .labelling import VIEWING_SIDES, LabellingConfig
from .pose import SolverConfig, solve_pose

__all__ = ["Hypothesis", "Resolution", "resolve_labelling", "camera_sides"]

_SOLVER = SolverConfig(method="sqpnp", refine=True)
_MIN_FIT_POINTS = 4
_OPPOSITE = {"port": "starboard", "starboard": "port", "bow": "stern", "stern": "bow"}


@dataclass(frozen=True)
class Hypothesis:
    """One joint labelling of the vessel's cuboid targets and its rigid fit.

    Attributes
    ----------
    assignment : tuple of (str, int, int)
        (target name, candidate index, labelling index), sorted by target name.
    R, t : ndarray (3, 3), (3,)
        T_cam_from_vessel of the joint fit (metres).
    rms_px : float
        Joint reprojection RMS, raw pixels.
    points : tuple of (str, str, int, int)
        (target, corner name, candidate index, image corner index) of every fitted point.
    residuals_px : ndarray (M,)
        Reprojection distance of each of ``points``, pixels.
    """

    assignment: tuple[tuple[str, int, int], ...]
    R: np.ndarray
    t: np.ndarray
    rms_px: float
    points: tuple[tuple[str, str, int, int], ...]
    residuals_px: np.ndarray

    @property
    def n_targets(self) -> int:
        return len(self.assignment)


@dataclass(frozen=True)
class Resolution:
    """The chosen hypothesis, its best rival (or None), their RMS ratio, fits evaluated."""

    best: Hypothesis
    runner_up: Hypothesis | None
    runner_up_ratio: float
    hypotheses_considered: int


def camera_sides(hyp: Hypothesis) -> tuple[str, str]:
    """Where a hypothesis puts the camera: ("starboard" | "port", "bow" | "stern")."""
    eye = -hyp.R.T @ hyp.t  # the camera centre in vessel axes
    return ("port" if eye[1] > 0 else "starboard", "bow" if eye[0] > 0 else "stern")


def resolve_labelling(candidates, labellings, camera: CameraModel, targets,
                      config: LabellingConfig) -> Resolution:
    """Choose the labelling of all cuboid targets by one joint rigid fit (module docstring).

    Parameters
    ----------
    candidates : sequence of CubeCandidate
    labellings : sequence of tuple of Labelling
        Per candidate, from :func:`~.labelling.enumerate_labellings`.
    camera : CameraModel
    targets : sequence of Target
        The vessel's cuboid targets (points in vessel axes).
    config : LabellingConfig

    Raises
    ------
    TrackingError
        No hypothesis fits, or the best one is not clearly better than its best rival.
    """
    search = _Search(list(candidates), list(labellings), camera, {t.name: t for t in targets}, config)
    found: dict[tuple, Hypothesis] = {}
    for tname in search.targets:
        for ci, labs in enumerate(search.labellings):
            for li in range(len(labs)):
                hyp = search.from_anchor(tname, ci, li)
                if hyp is not None:
                    found.setdefault(hyp.assignment, hyp)
    if not found:
        raise TrackingError(
            f"found {len(search.candidates)} cube candidate(s) but no labelling of them fits the vessel's "
            f"cuboid targets {sorted(search.targets)} within {config.max_rms_px} px ({search.fits} fits"
            f"{', viewing side ' + ' '.join(config.viewing_side) if config.viewing_side else ''}); check the "
            "vessel geometry, the camera calibration and the viewing side, or give a seed")
    return search.decide(list(found.values()))


@dataclass
class _Search:
    candidates: list
    labellings: list
    camera: CameraModel
    targets: dict[str, Target]
    config: LabellingConfig
    fits: int = 0

    def from_anchor(self, tname: str, ci: int, li: int) -> Hypothesis | None:
        """The hypothesis grown from one target's candidate and labelling, or None."""
        anchor = self._fit(((tname, ci, li),))
        if anchor is None:
            return None
        assignment = [(tname, ci, li)]
        for other in self.targets:
            if other != tname:
                match = self._nearest(other, anchor, assignment)
                if match is not None:
                    assignment.append((other, *match))
        hyp = self._cleaned(self._fit(tuple(sorted(assignment))))
        while hyp is not None and hyp.rms_px > self.config.max_rms_px and len(assignment) > 1:
            assignment.remove(self._worst_other(hyp, tname, assignment))
            hyp = self._cleaned(self._fit(tuple(sorted(assignment))))
        if hyp is None or hyp.rms_px > self.config.max_rms_px or not self._plausible(hyp):
            return None
        return hyp

    def _fit(self, assignment, exclude: frozenset = frozenset()) -> Hypothesis | None:
        X, x, keys = [], [], []
        for tname, ci, li in assignment:
            cand, lab = self.candidates[ci], self.labellings[ci][li]
            for k in np.flatnonzero(cand.observed):
                if (tname, lab.corners[k]) not in exclude:
                    X.append(self.targets[tname].points_m[lab.corners[k]])
                    x.append(cand.xy_px[k])
                    keys.append((tname, lab.corners[k], ci, int(k)))
        if len(X) < _MIN_FIT_POINTS:
            return None
        self.fits += 1
        try:
            est = solve_pose(np.array(X), np.array(x), self.camera, _SOLVER)
        except PoseError:
            return None
        if np.any((np.array(X) @ est.R.T + est.t)[:, 2] <= 0):
            return None  # a pose with the target behind the camera
        return Hypothesis(tuple(assignment), est.R, est.t, est.rms_px, tuple(keys), est.residuals_px)

    def _cleaned(self, hyp: Hypothesis | None) -> Hypothesis | None:
        """The fit again without its outlying corners (a glint or an occluder near them)."""
        if hyp is None:
            return None
        res = hyp.residuals_px
        bad = res > max(self.config.outlier_px, 4 * float(np.median(res)))
        if not bad.any() or bad.sum() > len(res) // 4:
            return hyp
        exclude = frozenset((p[0], p[1]) for p, b in zip(hyp.points, bad) if b)
        return self._fit(hyp.assignment, exclude) or hyp

    def _nearest(self, tname: str, anchor: Hypothesis, assignment) -> tuple[int, int] | None:
        """The free (candidate, labelling) nearest to the target's projection under ``anchor``."""
        taken = {f for _, ci, _ in assignment for f in self.candidates[ci].face_ids}
        used = {ci for _, ci, _ in assignment}
        target = self.targets[tname]
        # Labellings only permute corner names: project every corner once.
        xy = self.camera.project_pose(target.points_array(), anchor.R, anchor.t)
        proj = dict(zip(target.point_names, xy))
        best, best_d = None, np.inf
        for cj, cand in enumerate(self.candidates):
            if cj in used or taken & set(cand.face_ids):
                continue
            obs = np.flatnonzero(cand.observed)
            tol = 5.0 + self.config.match_fraction * cand.size_px
            for lj, lab in enumerate(self.labellings[cj]):
                diff = np.array([proj[lab.corners[k]] for k in obs]) - cand.xy_px[obs]
                d = float(np.sqrt(np.mean(np.sum(diff**2, axis=1))))
                if d < tol and d < best_d:
                    best, best_d = (cj, lj), d
        return best

    @staticmethod
    def _worst_other(hyp: Hypothesis, anchor: str, assignment) -> tuple[str, int, int]:
        res: dict[str, list[float]] = {}
        for (tname, *_), r in zip(hyp.points, hyp.residuals_px):
            res.setdefault(tname, []).append(float(r))
        others = [a for a in assignment if a[0] != anchor]
        return max(others, key=lambda a: float(np.mean(np.square(res.get(a[0], [0.0])))))

    def _plausible(self, hyp: Hypothesis) -> bool:
        """Every labelled face faces the camera, and the camera is on the declared side."""
        for tname, ci, li in hyp.assignment:
            seen = set(cuboid_view(self.targets[tname], hyp.R, hyp.t, min_cos=0.0).faces)
            if not set(self.labellings[ci][li].faces) <= seen:
                return False
        eye = -hyp.R.T @ hyp.t  # the camera centre in vessel axes
        # A declared side rules a hypothesis out only when it puts the camera clearly on the
        # other side (beyond 10 degrees): near the boundary (a lone cube seen along its
        # diagonal) both labellings survive, and the ratio test then refuses instead of
        # letting noise pick one.
        margin = np.sin(np.radians(10.0)) * float(np.hypot(eye[0], eye[1]))
        return all(eye[VIEWING_SIDES[w][0]] * VIEWING_SIDES[w][1] > -margin for w in self.config.viewing_side)

    def _rivals(self, a: Hypothesis, b: Hypothesis) -> bool:
        """True when a and b put some corner of their targets in clearly different places."""
        names = sorted({t for t, _, _ in a.assignment + b.assignment})
        X = np.concatenate([self.targets[n].points_array() for n in names])
        d = np.linalg.norm(self.camera.project_pose(X, a.R, a.t) - self.camera.project_pose(X, b.R, b.t),
                           axis=1)
        size = min(self.candidates[ci].size_px for _, ci, _ in a.assignment + b.assignment)
        return bool(d.max() > max(3.0, self.config.rival_fraction * size))

    def decide(self, hyps: list[Hypothesis]) -> Resolution:
        n_best = max(h.n_targets for h in hyps)
        pool = sorted((h for h in hyps if h.n_targets == n_best), key=lambda h: h.rms_px)
        best = pool[0]
        rivals = [h for h in pool[1:] if self._rivals(best, h)]
        runner = rivals[0] if rivals else None
        ratio = np.inf if runner is None else runner.rms_px / max(best.rms_px, self.config.rms_floor_px)
        if ratio < self.config.min_ratio:
            raise TrackingError(self._ambiguity_message(best, rivals))
        return Resolution(best, runner, float(ratio), self.fits)

    def _ambiguity_message(self, best: Hypothesis, rivals: list[Hypothesis]) -> str:
        runner = rivals[0]
        names = ", ".join(t for t, _, _ in best.assignment)
        sides_best, sides_runner = camera_sides(best), camera_sides(runner)
        differ = [w for w in sides_best if w not in sides_runner]
        hint = (f"they put the camera on the {'-'.join(sides_best)} and on the {'-'.join(sides_runner)} "
                f"side, so viewing_side {differ[0]!r} or {_OPPOSITE[differ[0]]!r} decides" if differ else
                "they put the camera on the same side of the vessel")
        return (
            f"the labelling of the cuboid targets is ambiguous: {1 + len(rivals)} different labellings of "
            f"{names} fit (best rms {best.rms_px:.2f} px, runner-up {runner.rms_px:.2f} px; the runner-up "
            f"must be {self.config.min_ratio:g}x worse); {hint}. Identical cubes are symmetric (one alone "
            "fits 4 yaws, two at one deck height also fit a half turn of the vessel): give a seed or the "
            "camera's viewing side (LabellingConfig.viewing_side)")
