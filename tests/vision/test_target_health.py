"""Target health against geometry: targets projected with a known pose, one moved by a known offset."""

import cv2
import numpy as np
import pytest

from vesselmotion.synth.presets import study_camera
from vesselmotion.targets import cuboid_corners
from vesselmotion.vision.joint import refine_pose_weighted
from vesselmotion.vision.target_health import HealthConfig, TargetHealthMonitor, own_pose_steps
from vesselmotion.vision.target_measure import PointObs

CAM = study_camera((1920, 1080))
# Camera 3 m off the vessel's starboard side, looking to port and 20 deg down
# (T_cam_from_vessel): camera x = vessel x, camera y (down) = -z, camera z = +y, then tilted.
_TILT = np.radians(20)
R0 = np.array([[1, 0, 0], [0, np.cos(_TILT), -np.sin(_TILT)], [0, np.sin(_TILT), np.cos(_TILT)]]) @ np.array(
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
T0 = np.array([0.0, 0.1, 3.0])
TARGETS = {
    "fwd": cuboid_corners([0.08] * 3, [0.5, -0.05, 0.1], [0, 0, 0]),
    "aft": cuboid_corners([0.08] * 3, [-0.5, -0.05, 0.1], [0, 0, 20]),
    "mid": cuboid_corners([0.2, 0.12, 0.1], [0.0, 0.05, 0.15], [0, 0, 0]),
}
SIGMA_PX = 0.05


def _frame(rng, names, moved=None, offset=np.zeros(3), pose_jitter=0.002, noise_px=SIGMA_PX):
    """One frame: a vessel pose near (R0, T0), every corner of the named targets projected
    (the moved target's corners really ``offset`` from where they are declared) plus noise."""
    w = rng.normal(0, pose_jitter, 3)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    R = R0 @ (np.eye(3) + K + K @ K / 2)
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt
    t = T0 + rng.normal(0, 0.002, 3)
    obs = []
    for name in names:
        for pname, X in TARGETS[name].items():
            real = X + (offset if name == moved else 0)
            uv = CAM.project_pose(real[None], R, t)[0] + rng.normal(0, noise_px, 2)
            obs.append(PointObs(name, pname, X, uv, SIGMA_PX))
    return obs, R, t


def _solve(obs, R, t):
    wp = refine_pose_weighted([o.xyz_m for o in obs], [o.xy_px for o in obs], [o.sigma_px for o in obs], CAM, R, t)
    return wp.R, wp.t


def _run(names, moved=None, offset=(0, 0, 0), at=150, n=300, config=None, seed=0):
    rng = np.random.default_rng(seed)
    mon = TargetHealthMonitor(config or HealthConfig())
    log = []
    for k in range(n):
        every, R, t = _frame(rng, names, moved if k >= at else None, np.asarray(offset, float))
        obs = [o for o in every if o.target not in mon.excluded]
        Rs, ts = _solve(obs, R, t)
        states, event = mon.update(CAM, Rs, ts, obs)
        # The vessel origin's position error, vessel axes: protected solve and one that
        # keeps every target.
        err = Rs.T @ (ts - t)
        Ru, tu = _solve(every, R, t)
        log.append((k, states, event, err, Ru.T @ (tu - t)))
    return mon, log


def test_own_pose_steps_recover_a_moved_target():
    # Noise-free: the joint pose of three targets, one of them 3 mm off its declaration.
    rng = np.random.default_rng(1)
    obs, R, t = _frame(rng, ("fwd", "aft", "mid"), "aft", np.array([0.003, 0.0, 0.0]), pose_jitter=0, noise_px=0)
    Rs, ts = _solve(obs, R, t)
    steps, _ = own_pose_steps(CAM, Rs, ts, [o.xyz_m for o in obs], [o.xy_px for o in obs],
                           [o.sigma_px for o in obs], [o.target for o in obs])
    # The undisturbed targets' own poses agree with each other; the moved one's differs by
    # exactly the move: its centroid, put through its own pose, lands 3 mm (vessel x) away.
    def pose(step):
        rv = cv2.Rodrigues(Rs)[0].ravel() + step[:3]
        return cv2.Rodrigues(rv)[0], ts + step[3:]
    Rf, tf = pose(steps["fwd"])
    Ra, ta = pose(steps["aft"])
    c = np.mean(list(TARGETS["aft"].values()), axis=0)
    d_vessel = Rf.T @ ((Ra @ c + ta) - (Rf @ c + tf))
    # Own pose of aft maps declared c to where the real (moved) corners are: Ra c + ta = Rf (c + 3 mm) + tf.
    assert d_vessel == pytest.approx([0.003, 0, 0], abs=2e-4)


def test_untouched_targets_raise_nothing():
    mon, log = _run(("fwd", "aft", "mid"), n=400)
    assert mon.events == []
    assert all(set(s.values()) <= {"learning", "ok"} for _, s, _, _, _ in log)
    assert {s["fwd"] for _, s, _, _, _ in log[120:]} == {"ok"}


def test_a_bumped_target_is_flagged_and_left_out():
    mon, log = _run(("fwd", "aft", "mid"), moved="aft", offset=(0.002, 0.0, 0.0), at=150, n=300)
    loose = [(k, e) for k, _, e, _, _ in log if e is not None and e.state == "loose"]
    assert len(loose) == 1
    k, event = loose[0]
    assert event.targets == ("aft",)
    assert 150 <= k <= 150 + HealthConfig().window_frames  # flagged within one window of the bump
    assert mon.excluded == {"aft"}
    assert log[-1][1]["aft"] == "excluded"
    assert "moved against the other targets" in event.describe()
    # Nothing is flagged before the bump, and the first event points back at it.
    assert all(e is None for k2, _, e, _, _ in log if k2 < 150)
    k_first, first = next((k2, e) for k2, _, e, _, _ in log if e is not None)
    assert abs(k_first - first.began_updates_ago - 150) <= 3
    # After the exclusion the solve follows the true pose again: the bump's pull on a solve
    # that kept every target is gone (means over the frames, the noise averaged out).
    after = [k2 > k + 1 for k2, *_ in log]
    kept = np.mean([u for a, (*_, u) in zip(after, log) if a], axis=0)
    protected = np.mean([e for a, (*_, e, _) in zip(after, log) if a], axis=0)
    assert np.linalg.norm(kept) > 0.5e-3
    assert np.linalg.norm(protected) < 0.1e-3


def test_two_targets_disagree_and_nothing_is_excluded():
    mon, log = _run(("fwd", "mid"), moved="fwd", offset=(0.0, 0.0, 0.004), at=150, n=260)
    events = [e for _, _, e, _, _ in log if e is not None]
    assert [e.state for e in events] == ["disagree"]  # raised once, not every frame
    assert set(events[0].targets) == {"fwd", "mid"}
    assert mon.excluded == set()
    assert log[-1][1] == {"fwd": "disagree", "mid": "disagree"}


def test_hand_over_keeps_the_motions_continuous():
    # A systematic error: target "mid" is declared 1 mm off where it really sits, from the
    # start. The joint pose carries a share of that; when "aft" is later left out, the rest's
    # pose carries a different share: without the hand-over the pose would step.
    rng = np.random.default_rng(4)
    mon = TargetHealthMonitor(HealthConfig())
    bias = np.array([0.0, 0.0, 0.001])
    before, after = [], []
    for k in range(320):
        obs_true, R, t = _frame(rng, ("fwd", "aft", "mid"), "aft" if k >= 150 else None, np.array([0.0, 0.004, 0.0]))
        obs = []
        for o in obs_true:
            uv = o.xy_px
            if o.target == "mid":
                uv = CAM.project_pose((o.xyz_m + bias)[None], R, t)[0] + (o.xy_px - CAM.project_pose(o.xyz_m[None], R, t)[0])
            obs.append(PointObs(o.target, o.name, o.xyz_m, uv, o.sigma_px))
        obs = [o for o in obs if o.target not in mon.excluded]
        Rs, ts = _solve(obs, R, t)
        mon.update(CAM, Rs, ts, obs)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Rs, ts
        Tr = mon.corrected(T)
        T_true = np.eye(4)
        T_true[:3, :3], T_true[:3, 3] = R, t
        # The vessel's pose error (the CoG's position error) relative to the true pose.
        err = (np.linalg.inv(T_true) @ Tr)[:3, 3]
        (before if k < 150 else after).append((k, err))
    assert mon.excluded == {"aft"}
    flagged = next(k for k, e in mon.events if e.state == "loose") - 1
    bias_before = np.mean([e for k, e in before[100:]], axis=0)
    bias_after = np.mean([e for k, e in after if k > flagged + 5], axis=0)
    # The step between the two systematic errors is removed to within the noise.
    assert np.linalg.norm(bias_after - bias_before) < 0.1e-3, (bias_before, bias_after)


def test_config_refuses_nonsense():
    with pytest.raises(ValueError, match="baseline_frames"):
        HealthConfig(baseline_frames=3)
    with pytest.raises(ValueError, match="change_z"):
        HealthConfig(change_z=0)
