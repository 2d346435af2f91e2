"""Rotations: ZYX roll-pitch-yaw, against hand-worked matrices and scipy's implementation."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vesselmotion.motion.rotations import (
    matrix_from_rotvec,
    matrix_from_rpy,
    mean_rotation,
    nearest_rotation,
    rotation_angle,
    rotvec_from_matrix,
    rpy_from_matrix,
)

RNG_SEED = 20240611


def _wrap(a):
    return np.angle(np.exp(1j * np.asarray(a)))


def _random_rpy(rng, n):
    return np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi / 2, np.pi / 2, n),
                            rng.uniform(-np.pi, np.pi, n)])


def test_hand_worked_roll90_yaw90():
    # Rx(90) = [[1,0,0],[0,0,-1],[0,1,0]], Rz(90) = [[0,-1,0],[1,0,0],[0,0,1]];
    # Rz @ Rx = [[0,0,1],[1,0,0],[0,1,0]] (worked by hand).
    expected = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    R = matrix_from_rpy(np.radians([90.0, 0.0, 90.0]))
    np.testing.assert_allclose(R, expected, atol=1e-15)
    np.testing.assert_allclose(np.degrees(rpy_from_matrix(expected)), [90.0, 0.0, 90.0], atol=1e-12)


def test_hand_worked_pitch_only():
    # Ry(30): [[c,0,s],[0,1,0],[-s,0,c]]; the bow (x) goes down when pitch > 0 (z up).
    c, s = np.sqrt(3) / 2, 0.5
    R = matrix_from_rpy(np.radians([0.0, 30.0, 0.0]))
    np.testing.assert_allclose(R, [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-15)
    assert (R @ [1.0, 0, 0])[2] < 0


def test_matches_scipy_intrinsic_zyx():
    rng = np.random.default_rng(RNG_SEED)
    rpy = _random_rpy(rng, 500)
    ours = matrix_from_rpy(rpy)
    theirs = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    np.testing.assert_allclose(ours, theirs, atol=1e-14)


def test_round_trip_rpy_matrix_rpy():
    rng = np.random.default_rng(RNG_SEED + 1)
    rpy = _random_rpy(rng, 2000)
    back = rpy_from_matrix(matrix_from_rpy(rpy))
    assert np.max(np.abs(_wrap(back - rpy))) < 1e-12


def test_round_trip_matrix_rpy_matrix():
    R = Rotation.random(2000, random_state=np.random.RandomState(RNG_SEED)).as_matrix()
    rpy = rpy_from_matrix(R)
    assert np.all(np.abs(rpy[:, 1]) <= np.pi / 2)
    np.testing.assert_allclose(matrix_from_rpy(rpy), R, atol=1e-12)


@pytest.mark.parametrize("pitch_deg", [90.0, -90.0])
def test_gimbal_lock_exact(pitch_deg):
    rng = np.random.default_rng(RNG_SEED + 3)
    for roll, yaw in rng.uniform(-np.pi, np.pi, (200, 2)):
        R = matrix_from_rpy([roll, np.radians(pitch_deg), yaw])
        r, p, y = rpy_from_matrix(R)
        assert r == 0.0
        assert p == pytest.approx(np.radians(pitch_deg), abs=1e-15)
        # At +90 deg only yaw - roll is observable, at -90 deg only yaw + roll.
        combined = yaw - roll if pitch_deg > 0 else yaw + roll
        assert abs(_wrap(y - combined)) < 1e-12
        np.testing.assert_allclose(matrix_from_rpy([r, p, y]), R, atol=1e-12)


@pytest.mark.parametrize("pitch_deg", [90.0 - 1e-7, -90.0 + 1e-7])
def test_just_off_gimbal_lock(pitch_deg):
    rng = np.random.default_rng(RNG_SEED + 4)
    rpy = np.column_stack([rng.uniform(-np.pi, np.pi, 200), np.full(200, np.radians(pitch_deg)),
                           rng.uniform(-np.pi, np.pi, 200)])
    R = matrix_from_rpy(rpy)
    back = rpy_from_matrix(R)
    # Not locked: roll and yaw come back individually (their conditioning ~ eps / cos(pitch)),
    # and pitch, from atan2, to rounding.
    assert np.max(np.abs(_wrap(back[:, 0] - rpy[:, 0]))) < 3e-9
    assert np.max(np.abs(_wrap(back[:, 2] - rpy[:, 2]))) < 3e-9
    assert np.max(np.abs(back[:, 1] - rpy[:, 1])) < 1e-14
    assert np.max(np.abs(matrix_from_rpy(back) - R)) < 1e-12


def test_rpy_shapes_and_empty():
    assert matrix_from_rpy(np.empty((0, 3))).shape == (0, 3, 3)
    assert rpy_from_matrix(np.empty((0, 3, 3))).shape == (0, 3)
    with pytest.raises(ValueError, match="shape"):
        matrix_from_rpy([1.0, 2.0])
    with pytest.raises(ValueError, match="shape"):
        rpy_from_matrix(np.eye(2))


def test_rotvec_against_scipy():
    rng = np.random.default_rng(RNG_SEED + 5)
    for v in rng.normal(size=(100, 3)):
        np.testing.assert_allclose(matrix_from_rotvec(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-13)
        R = Rotation.from_rotvec(v).as_matrix()
        np.testing.assert_allclose(matrix_from_rotvec(rotvec_from_matrix(R)), R, atol=1e-10)


def test_rotation_angle_hand_worked():
    Rz30 = matrix_from_rpy(np.radians([0, 0, 30.0]))
    assert rotation_angle(np.eye(3), Rz30) == pytest.approx(np.radians(30.0), abs=1e-12)


def test_nearest_rotation_projects_noisy_matrix():
    R = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_matrix()
    noisy = R + 1e-6 * np.random.default_rng(RNG_SEED + 6).normal(size=(3, 3))
    P = nearest_rotation(noisy)
    np.testing.assert_allclose(P @ P.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(P) == pytest.approx(1.0, abs=1e-14)
    assert np.max(np.abs(P - R)) < 1e-5
    # A reflection's nearest proper rotation has det +1.
    assert np.linalg.det(nearest_rotation(np.diag([1.0, 1.0, -1.0]))) == pytest.approx(1.0)


def test_mean_rotation_planar_hand_worked():
    # For rotations about one axis the chordal mean is atan2(sum sin, sum cos).
    angles = np.radians([10.0, 20.0, 60.0])
    R = matrix_from_rpy(np.column_stack([np.zeros(3), np.zeros(3), angles]))
    expected = np.arctan2(np.sin(angles).sum(), np.cos(angles).sum())
    np.testing.assert_allclose(mean_rotation(R), matrix_from_rpy([0, 0, expected]), atol=1e-14)


def test_mean_rotation_matches_scipy():
    rs = np.random.RandomState(RNG_SEED)
    base = Rotation.random(random_state=rs)
    spread = Rotation.from_rotvec(0.3 * rs.normal(size=(50, 3)))
    Rs = base * spread
    np.testing.assert_allclose(mean_rotation(Rs.as_matrix()), Rs.mean().as_matrix(), atol=1e-12)
    with pytest.raises(ValueError, match="N >= 1"):
        mean_rotation(np.empty((0, 3, 3)))
