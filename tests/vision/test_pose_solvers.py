"""Pose solvers behind solve_pose: known poses with distortion, RANSAC, refusals, benchmark."""

import numpy as np
import pytest

from vesselmotion.errors import PoseError
from vesselmotion.motion.rotations import matrix_from_rpy, rotation_angle
from vesselmotion.targets import cuboid_corners
from vesselmotion.vision.camera import CameraModel
from vesselmotion.vision.pose import DEFAULT_SOLVER, SOLVERS, PoseEstimate, SolverConfig, solve_pose

CAMERA = CameraModel(
    np.array([[1500.0, 0, 963.2], [0, 1500.7, 537.4], [0, 0, 1]]),
    np.array([-0.12, 0.05, 0.0004, -0.0003, 0.0]),
    (1920, 1080),
)
# Two 8-cm cubes 1.1 m apart on a model's deck: 16 non-coplanar points, vessel axes.
TWO_CUBES = np.array(
    [p for x in (0.55, -0.55) for p in cuboid_corners([0.08] * 3, [x, 0, 0.10], [0, 0, 0]).values()]
)
# A planar target: a 3x3 grid of points on z = 0, 20 cm across.
PLANAR = np.array([[x, y, 0.0] for x in (-0.1, 0, 0.1) for y in (-0.1, 0, 0.1)])


def _look_at(cam_pos, aim):
    """T_cam_from_vessel of a camera at cam_pos (vessel axes, z up) looking at aim."""
    f = np.asarray(aim, float) - cam_pos
    f /= np.linalg.norm(f)
    right = np.cross(f, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    R = np.stack([right, np.cross(f, right), f])
    return R, -R @ cam_pos


# An oblique view from 3 m, 30 deg down, off to port-aft, aimed off-centre so that the
# target sits where the lens distortion is several pixels.
R_TRUE, T_TRUE = _look_at(np.array([-1.5, 2.0, 1.5]), [0.4, 0.3, 0.0])


def _points_for(method):
    return PLANAR if method == "ippe" else TWO_CUBES


@pytest.mark.parametrize("method", SOLVERS)
@pytest.mark.parametrize("refine", [False, True])
def test_every_solver_recovers_a_known_pose_through_distortion(method, refine):
    obj = _points_for(method)
    img = CAMERA.project_pose(obj, R_TRUE, T_TRUE)
    # The distortion is not negligible here: ignoring it would move points by > 1.5 px.
    assert np.abs(CAMERA.undistorted_pixels(img) - img).max() > 1.5
    est = solve_pose(obj, img, CAMERA, SolverConfig(method=method, refine=refine))
    tol_m, tol_rad = (1e-7, 1e-7) if refine else (2e-4, 1e-4)
    assert np.abs(est.t - T_TRUE).max() < tol_m
    assert rotation_angle(est.R, R_TRUE) < tol_rad
    assert est.rms_px < (1e-5 if refine else 0.5)
    assert est.n_points == len(obj) and est.inliers.all()
    assert est.solver == method + ("+lm" if refine else "")
    assert est.residuals_px.shape == (len(obj),)


def test_ransac_rejects_two_gross_outliers_of_fourteen():
    rng = np.random.default_rng(5)
    obj = TWO_CUBES[:14]
    img = CAMERA.project_pose(obj, R_TRUE, T_TRUE) + rng.normal(0, 0.1, (14, 2))
    img[3] += [40.0, -25.0]
    img[11] += [-30.0, 0.0]
    plain = solve_pose(obj, img, CAMERA)
    assert plain.rms_px > 5  # the outliers spoil a least-squares fit
    for method in ("sqpnp", "epnp", "iterative", "posit"):
        est = solve_pose(obj, img, CAMERA, SolverConfig(method=method, ransac=True))
        expected = np.ones(14, bool)
        expected[[3, 11]] = False
        np.testing.assert_array_equal(est.inliers, expected)
        assert est.n_points == 12 and est.solver == method + "+ransac+lm"
        assert np.linalg.norm(est.t - T_TRUE) < 5e-3
        assert np.degrees(rotation_angle(est.R, R_TRUE)) < 0.2
        assert est.rms_px < 0.3
        # Residuals are raw pixels, outliers included: they show the injected offsets.
        assert est.residuals_px[3] == pytest.approx(np.hypot(40, 25), abs=1.0)
        assert est.residuals_px[11] == pytest.approx(30.0, abs=1.0)


@pytest.mark.parametrize(
    "method, n, need",
    [("sqpnp", 0, 3), ("sqpnp", 2, 3), ("epnp", 3, 4), ("iterative", 5, 6), ("posit", 3, 4),
     ("ippe", 3, 4)],
)
def test_too_few_points_say_how_many_are_needed(method, n, need):
    obj = _points_for(method)[:n]
    img = CAMERA.project_pose(obj, R_TRUE, T_TRUE)
    with pytest.raises(PoseError, match=f"needs at least {need} points.*, got {n}"):
        solve_pose(obj, img, CAMERA, SolverConfig(method=method))


def test_ransac_needs_six_points():
    obj = TWO_CUBES[:5]
    with pytest.raises(PoseError, match="with RANSAC needs at least 6 points, got 5"):
        solve_pose(obj, CAMERA.project_pose(obj, R_TRUE, T_TRUE), CAMERA, SolverConfig(ransac=True))


def test_iterative_with_a_guess_works_from_three_points_and_uses_the_guess():
    obj = TWO_CUBES[[0, 6, 13]]
    img = CAMERA.project_pose(obj, R_TRUE, T_TRUE)
    guess = (matrix_from_rpy(np.radians([1.0, -1.0, 0.5])) @ R_TRUE, T_TRUE + [0.01, -0.01, 0.02])
    est = solve_pose(obj, img, CAMERA, SolverConfig(method="iterative"), guess=guess)
    assert est.solver == "iterative+lm"
    assert np.abs(est.t - T_TRUE).max() < 1e-6
    hint = r"\(4 if coplanar, 3 with a guess\)"
    with pytest.raises(PoseError, match=f"needs at least 6 points {hint}, got 3"):
        solve_pose(obj, img, CAMERA, SolverConfig(method="iterative"))


def test_wrong_geometry_for_the_method_is_refused():
    img = CAMERA.project_pose(TWO_CUBES, R_TRUE, T_TRUE)
    with pytest.raises(PoseError, match="ippe needs coplanar"):
        solve_pose(TWO_CUBES, img, CAMERA, SolverConfig(method="ippe"))
    with pytest.raises(PoseError, match="posit needs non-coplanar"):
        solve_pose(PLANAR, CAMERA.project_pose(PLANAR, R_TRUE, T_TRUE), CAMERA,
                   SolverConfig(method="posit"))


def test_bad_inputs_and_config_are_refused():
    img = CAMERA.project_pose(TWO_CUBES, R_TRUE, T_TRUE)
    with pytest.raises(PoseError, match="16 object points but 15 image points"):
        solve_pose(TWO_CUBES, img[:15], CAMERA)
    bad = img.copy()
    bad[2] = np.nan
    with pytest.raises(PoseError, match="NaN"):
        solve_pose(TWO_CUBES, bad, CAMERA)
    with pytest.raises(PoseError, match="unknown pose solver 'dls'"):
        SolverConfig(method="dls")
    with pytest.raises(PoseError, match="ransac_threshold_px"):
        SolverConfig(ransac_threshold_px=0.0)


def test_pose_estimate_validates_shapes():
    with pytest.raises(ValueError, match=r"R must have shape \(3, 3\)"):
        PoseEstimate(np.eye(2), np.zeros(3), 0.0, 0, np.ones(0, bool), "x", np.zeros(0))
    with pytest.raises(ValueError, match="same shape"):
        PoseEstimate(np.eye(3), np.zeros(3), 0.0, 0, np.ones(3, bool), "x", np.zeros(2))


def _oblique_scene(rng, noise_px):
    d, elev, az = rng.uniform(2.5, 3.5), np.radians(rng.uniform(15, 45)), rng.uniform(0, 2 * np.pi)
    cam = d * np.array([np.cos(elev) * np.cos(az), np.cos(elev) * np.sin(az), np.sin(elev)])
    R_cv, t_cv = _look_at(cam, rng.uniform(-0.4, 0.4, 3) * [1, 1, 0.3])
    R = R_cv @ matrix_from_rpy(np.radians(rng.uniform(-5, 5, 3)))
    t = t_cv + R_cv @ rng.uniform(-0.05, 0.05, 3)
    return R, t, CAMERA.project_pose(TWO_CUBES, R, t) + rng.normal(0, noise_px, (16, 2))


def test_default_solver_is_the_most_accurate_on_the_two_cube_benchmark():
    # A smaller run of the benchmark in vesselmotion.vision.pose's docstring.
    rng = np.random.default_rng(20240607)
    scenes = [_oblique_scene(rng, 0.1) for _ in range(80)]
    rmse = {}
    for method in ("sqpnp", "epnp", "iterative", "posit"):
        for refine in (False, True):
            cfg = SolverConfig(method=method, refine=refine)
            errs = [np.linalg.norm(solve_pose(TWO_CUBES, img, CAMERA, cfg).t - t)
                    for R, t, img in scenes]
            rmse[(method, refine)] = float(np.sqrt(np.mean(np.square(errs))))
    default = rmse[(DEFAULT_SOLVER, SolverConfig().refine)]
    assert DEFAULT_SOLVER == "sqpnp" and SolverConfig().refine
    assert default <= 1.001 * min(rmse.values())
    assert default < 3e-3  # metres, at 3 m with 0.1 px noise
    assert rmse[("posit", False)] > 1.2 * default  # POSIT alone is not least squares
