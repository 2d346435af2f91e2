"""POSIT: a hand-worked first iteration, exact convergence, agreement with SQPnP, refusals."""

import cv2
import numpy as np
import pytest

from vesselmotion.errors import PoseError
from vesselmotion.motion.rotations import matrix_from_rotvec, matrix_from_rpy
from vesselmotion.vision.posit import posit

# A unit tetrahedron: M0 at the origin, M1..M3 on the axes, so A = I and B = pinv(A) = I.
TETRA = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])


def _normalised(M, R, t):
    P = M @ R.T + t
    return P[:, :2] / P[:, 2:]


def test_hand_worked_first_iteration_and_convergence():
    # Pose R = I, t = (1, 2, 10). Camera points P_i = M_i + t:
    #   P0 = (1, 2, 10) -> (x0, y0) = (0.1, 0.2)
    #   P1 = (2, 2, 10) -> (0.2, 0.2);  P2 = (1, 3, 10) -> (0.1, 0.3)
    #   P3 = (1, 2, 11) -> (1/11, 2/11)
    # First iteration, w_i = 1 (scaled orthography):
    #   x' = x_i - x0 = (0.1, 0, 1/11 - 1/10) = (1/10, 0, -1/110)
    #   y' = y_i - y0 = (0, 0.1, 2/11 - 2/10) = (0, 1/10, -2/110)
    #   I = B x' = (1/10, 0, -1/110),  J = B y' = (0, 1/10, -1/55)
    #   |I| = sqrt(1/100 + 1/12100) = sqrt(122)/110 = 0.1004124
    #   |J| = sqrt(1/100 + 4/12100) = sqrt(125)/110 = 0.1016395
    #   s = (|I| + |J|)/2 = 0.1010259,  Z0 = 1/s = 220/(sqrt(122) + sqrt(125)) = 9.898450
    # The z-components of I and J (the true ones are 0) are the orthographic error that
    # the next iterations remove.
    xy = _normalised(TETRA, np.eye(3), np.array([1.0, 2.0, 10.0]))
    first = posit(TETRA, xy, max_iterations=1)
    np.testing.assert_allclose(first.I, [0.1, 0.0, -1 / 110], atol=1e-15)
    np.testing.assert_allclose(first.J, [0.0, 0.1, -1 / 55], atol=1e-15)
    assert first.z0 == pytest.approx(9.898450, abs=1e-6)
    assert not first.converged

    final = posit(TETRA, xy)
    assert final.converged and 1 < final.iterations < 50
    np.testing.assert_allclose(final.R, np.eye(3), atol=1e-10)
    np.testing.assert_allclose(final.t, [1.0, 2.0, 10.0], atol=1e-9)
    assert final.z0 == pytest.approx(10.0, abs=1e-9)


def test_rotated_pose_and_any_reference_point_give_the_truth():
    R = matrix_from_rpy(np.radians([20.0, -35.0, 110.0]))
    t = np.array([0.3, -0.2, 4.0])
    M = np.array([[0, 0, 0], [0.4, 0, 0], [0, 0.3, 0], [0, 0, 0.5], [0.4, 0.3, 0.2],
                  [-0.1, 0.2, 0.4]])
    xy = _normalised(M, R, t)
    for ref in range(len(M)):
        res = posit(M, xy, reference_index=ref)
        assert res.converged
        np.testing.assert_allclose(res.R, R, atol=1e-9)
        np.testing.assert_allclose(res.t, t, atol=1e-8)


def test_noisy_points_still_give_a_proper_rotation():
    rng = np.random.default_rng(11)
    M = rng.uniform(-0.2, 0.2, (8, 3))
    xy = _normalised(M, matrix_from_rotvec([0.3, 0.2, -0.4]), np.array([0, 0, 2.0]))
    res = posit(M, xy + rng.normal(0, 1e-3, xy.shape))
    np.testing.assert_allclose(res.R @ res.R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(res.R) == pytest.approx(1.0, abs=1e-12)


def _random_scene(rng):
    n = int(rng.integers(5, 11))
    M = rng.uniform(-0.25, 0.25, (n, 3))
    R = matrix_from_rotvec(rng.normal(size=3))
    t = np.array([*rng.uniform(-0.3, 0.3, 2), rng.uniform(0.8, 4.0)])
    return M, R, t


def test_posit_agrees_with_sqpnp_on_random_noiseless_scenes():
    # 60 seeded scenes of 5-10 points in a 0.5-m box, 0.8-4 m away, any orientation.
    # Measured on 200 such scenes: POSIT converged to the truth in all of them (with
    # 4 points instead, it failed in 5 of 200; see vesselmotion.vision.posit).
    rng = np.random.default_rng(20240607)
    K = np.array([[800.0, 0, 320], [0, 800.0, 240], [0, 0, 1]])
    failures = 0
    for _ in range(60):
        M, R, t = _random_scene(rng)
        xy = _normalised(M, R, t)
        res = posit(M, xy)
        if not res.converged:
            failures += 1
            continue
        assert np.abs(res.R - R).max() < 1e-6 and np.abs(res.t - t).max() < 1e-6
        ok, rvec, tvec = cv2.solvePnP(M, xy @ K[:2, :2].T + K[:2, 2], K, None,
                                      flags=cv2.SOLVEPNP_SQPNP)
        assert ok
        assert np.abs(cv2.Rodrigues(rvec)[0] - R).max() < 1e-6
        assert np.abs(tvec.ravel() - t).max() < 1e-6
    assert failures <= 3  # at most 5 %


def test_coplanar_points_are_refused():
    M = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.2, 0.0]])
    xy = _normalised(M, np.eye(3), np.array([0, 0, 5.0]))
    with pytest.raises(PoseError, match="non-coplanar"):
        posit(M, xy)


@pytest.mark.parametrize("n", [0, 1, 3])
def test_too_few_points_are_refused(n):
    with pytest.raises(PoseError, match=f"at least 4 non-coplanar points, got {n}"):
        posit(TETRA[:n], np.zeros((n, 2)))


def test_mismatched_and_degenerate_inputs_are_refused():
    with pytest.raises(PoseError, match=r"shape \(4, 2\)"):
        posit(TETRA, np.zeros((3, 2)))
    with pytest.raises(PoseError, match="coincide"):
        posit(TETRA, np.zeros((4, 2)))
    with pytest.raises(PoseError, match="NaN"):
        posit(TETRA, np.full((4, 2), np.nan))
    with pytest.raises(PoseError, match="reference_index"):
        posit(TETRA, _normalised(TETRA, np.eye(3), np.array([0, 0, 5.0])), reference_index=4)
