"""Poses -> six motions, on exact synthetic data with an unknown camera pose."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vesselmotion.motion.poses import (
    Reference,
    T_cam_from_vessel_from_target_pose,
    measured_mask,
    motions_from_poses,
    reference_pose,
)

RNG_SEED = 7


def _T(rpy_deg, t_m):
    """4x4 from (roll, pitch, yaw) degrees via scipy (independent of our rotations module)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("ZYX", np.asarray(rpy_deg)[::-1], degrees=True).as_matrix()
    T[:3, 3] = t_m
    return T


def _random_motions(rng, n):
    """(n, 6) motions: metres up to 0.2, angles up to 25 deg; the first row is zero."""
    m = np.column_stack([rng.uniform(-0.2, 0.2, (n, 3)), rng.uniform(-25, 25, (n, 3))])
    m[0] = 0.0
    return m


def _camera_pose(rng):
    """A camera 5-10 m away looking roughly at the vessel, in arbitrary orientation."""
    return _T(rng.uniform(-180, 180, 3) * [1, 0.5, 1], rng.uniform(-3, 3, 3) + [0, 0, 8])


def _poses(T_c_e, motions):
    return np.array([T_c_e @ _T(m[3:], m[:3]) for m in motions])


def test_recovers_motions_with_unknown_camera_pose():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(5):
        truth = _random_motions(rng, 200)
        got = motions_from_poses(_poses(_camera_pose(rng), truth), Reference("first"))
        assert np.max(np.abs(got - truth)) < 1e-9


def test_hand_worked_heave_and_roll():
    # A level camera 10 m to starboard looking to port: camera x = earth x, camera y
    # (down) = earth -z, camera z = earth y, i.e. R = Rx(90 deg); the CoG is 10 m ahead
    # of the lens. The vessel rises 0.1 m and rolls 5 deg (starboard down).
    T_c_e = _T([90.0, 0.0, 0.0], [0.0, 0.0, 10.0])
    np.testing.assert_allclose(T_c_e[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)
    poses = np.array([T_c_e, T_c_e @ _T([5.0, 0.0, 0.0], [0.0, 0.0, 0.1])])
    got = motions_from_poses(poses)
    np.testing.assert_allclose(got, [[0, 0, 0, 0, 0, 0], [0, 0, 0.1, 5.0, 0, 0]], atol=1e-12)


def test_missing_frames_give_nan_rows_and_first_measured_is_reference():
    rng = np.random.default_rng(RNG_SEED + 1)
    truth = _random_motions(rng, 50)
    truth[:3] = np.nan            # first three frames lost
    truth[3] = 0.0                # the first measured frame defines earth axes
    truth[[10, 20]] = np.nan
    poses = _poses(_camera_pose(rng), np.nan_to_num(truth))
    poses[np.isnan(truth[:, 0])] = np.nan
    got = motions_from_poses(poses, Reference("first"))
    assert np.array_equal(np.isnan(got).all(axis=1), np.isnan(truth[:, 0]))
    ok = ~np.isnan(truth[:, 0])
    assert np.max(np.abs(got[ok] - truth[ok])) < 1e-9
    np.testing.assert_array_equal(measured_mask(poses), ok)


def test_reference_time_uses_nearest_measured_frame():
    rng = np.random.default_rng(RNG_SEED + 2)
    t = np.arange(100) * 0.04
    truth = _random_motions(rng, 100)
    truth[25] = 0.0               # t = 1.00 s is the reference instant
    poses = _poses(_camera_pose(rng), truth)
    got = motions_from_poses(poses, Reference("time", t_s=1.01), t_s=t)
    assert np.max(np.abs(got - truth)) < 1e-9
    poses[25] = np.nan            # not measured: the nearest measured one is frame 24 or 26
    ref = reference_pose(poses, t, Reference("time", t_s=1.005))
    np.testing.assert_allclose(ref, poses[26])


def test_reference_mean_of_symmetric_window_is_exact():
    # Poses in the window come in pairs (+a, -a) about the same axis and (+d, -d): their
    # chordal mean is the identity and their mean translation zero, so the reference is
    # the camera pose and the recovered motions equal the truth.
    rng = np.random.default_rng(RNG_SEED + 3)
    n = 60
    t = np.arange(n) * 0.1
    truth = _random_motions(rng, n)
    pairs = [(10, 11), (12, 13), (14, 15)]
    for i, j in pairs:
        axis = rng.normal(size=3)
        rv = axis / np.linalg.norm(axis) * np.radians(rng.uniform(1, 20))
        d = rng.uniform(-0.1, 0.1, 3)
        for k, sign in ((i, 1), (j, -1)):
            truth[k, :3] = sign * d
            truth[k, 3:] = Rotation.from_rotvec(sign * rv).as_euler("ZYX", degrees=True)[::-1]
    poses = _poses(_camera_pose(rng), truth)
    got = motions_from_poses(poses, Reference("mean", t_s=1.0, window_s=0.55), t_s=t)
    assert np.max(np.abs(got - truth)) < 1e-9


def test_reference_mean_equals_scipy_mean():
    rng = np.random.default_rng(RNG_SEED + 4)
    t = np.arange(30) * 0.5
    poses = _poses(_camera_pose(rng), _random_motions(rng, 30))
    sel = (t >= 2.0) & (t <= 6.0)
    ref = reference_pose(poses, t, Reference("mean", t_s=2.0, window_s=4.0))
    np.testing.assert_allclose(ref[:3, :3], Rotation.from_matrix(poses[sel, :3, :3]).mean().as_matrix(),
                               atol=1e-12)
    np.testing.assert_allclose(ref[:3, 3], poses[sel, :3, 3].mean(axis=0), atol=1e-12)


def test_explicit_reference_pose():
    rng = np.random.default_rng(RNG_SEED + 5)
    T_c_e = _camera_pose(rng)
    truth = _random_motions(rng, 20)
    truth[0] = [0.01, 0, 0, 0, 0, 1.0]   # no frame sits at the reference
    got = motions_from_poses(_poses(T_c_e, truth), T_c_e)
    assert np.max(np.abs(got - truth)) < 1e-9


def test_target_frame_poses():
    rng = np.random.default_rng(RNG_SEED + 6)
    T_c_e = _camera_pose(rng)
    T_v_t = _T([0, 0, 30.0], [0.55, 0.0, 0.10])     # a cube forward of the CoG, yawed
    truth = _random_motions(rng, 40)
    T_c_t = _poses(T_c_e, truth) @ T_v_t              # what a solver fed target-frame points sees
    T_c_v = T_cam_from_vessel_from_target_pose(T_c_t, T_v_t)
    assert np.max(np.abs(motions_from_poses(T_c_v) - truth)) < 1e-9
    single = T_cam_from_vessel_from_target_pose(T_c_t[3], T_v_t)
    np.testing.assert_allclose(single, T_c_v[3], atol=1e-14)
    with pytest.raises(ValueError, match="T_vessel_from_target"):
        T_cam_from_vessel_from_target_pose(T_c_t, np.eye(3))


def test_empty_and_errors():
    assert motions_from_poses(np.empty((0, 4, 4))).shape == (0, 6)
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        motions_from_poses(np.eye(4))
    with pytest.raises(ValueError, match="no measured frame"):
        motions_from_poses(np.full((5, 4, 4), np.nan))
    poses = np.repeat(np.eye(4)[None], 10, axis=0)
    t = np.arange(10.0)
    with pytest.raises(ValueError, match="reference window"):
        reference_pose(poses, t, Reference("mean", t_s=20.0, window_s=1.0))
    with pytest.raises(ValueError, match="needs the frame times"):
        motions_from_poses(poses, Reference("time", t_s=1.0))
    with pytest.raises(ValueError, match="10 values"):
        reference_pose(poses, t[:5], Reference("time", t_s=1.0))


@pytest.mark.parametrize("kwargs, match", [
    ({"kind": "last"}, "one of"),
    ({"kind": "time"}, "finite t_s"),
    ({"kind": "mean", "t_s": 0.0}, "window_s"),
    ({"kind": "mean", "t_s": 0.0, "window_s": -1.0}, "window_s"),
])
def test_reference_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Reference(**kwargs)


def test_poses_from_motions_is_the_inverse_of_motions_from_poses():
    from vesselmotion.motion.poses import poses_from_motions

    # Hand value: a pure 90 deg yaw and 1 m heave maps the bow (x) onto port (y), lifted.
    T = poses_from_motions([[0.0, 0.0, 1.0, 0.0, 0.0, 90.0]])[0]
    np.testing.assert_allclose(T @ [1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 1.0, 1.0], atol=1e-12)
    m = np.array([[0.01, -0.02, 0.003, 1.5, -0.7, 2.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(motions_from_poses(poses_from_motions(m), np.eye(4)), m, atol=1e-12)
