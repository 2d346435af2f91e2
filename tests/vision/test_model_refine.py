"""Model-based refinement on edge lines: exact lines give the exact pose; noise and outliers."""

import numpy as np
import pytest

from vesselmotion.motion.rotations import matrix_from_rpy
from vesselmotion.targets import CUBOID_EDGES, cuboid_corners
from vesselmotion.vision.camera import CameraModel
from vesselmotion.vision import model_refine
from vesselmotion.vision.model_refine import EdgeObs, refine_pose_on_edges

K = np.array([[1750.0, 0, 960], [0, 1750.0, 540], [0, 0, 1]])
CAMERA = CameraModel(K, np.array([-0.12, 0.05, 4e-4, -3e-4, 0.0]), (1920, 1080))
R_TRUE = matrix_from_rpy(np.radians([-115.0, 3.0, 40.0]))
T_TRUE = np.array([0.05, -0.02, 3.1])


def _cube_points():
    P = cuboid_corners(np.full(3, 0.08), np.array([0.3, 0.0, 0.1]), np.zeros(3))
    Q = cuboid_corners(np.full(3, 0.08), np.array([-0.5, 0.05, 0.1]), np.zeros(3))
    return [("a", P), ("b", Q)]


def _line(p, q):
    """The line through two undistorted pixel points: normal . x = offset."""
    d = (q - p) / np.linalg.norm(q - p)
    n = np.array([-d[1], d[0]])
    return n, float(n @ p)


def _edges(R, t, offset_noise_px=0.0, rng=None):
    out = []
    for name, P in _cube_points():
        for a, b in CUBOID_EDGES:
            ends = np.array([P[a], P[b]])
            Pc = ends @ R.T + t
            uv = np.column_stack([K[0, 0] * Pc[:, 0] / Pc[:, 2] + K[0, 2], K[1, 1] * Pc[:, 1] / Pc[:, 2] + K[1, 2]])
            n, d = _line(uv[0], uv[1])
            if rng is not None:
                d += rng.normal(0, offset_noise_px)
            out.append(EdgeObs(name, ends, n, d, max(offset_noise_px, 0.01), float(np.linalg.norm(uv[1] - uv[0]) - 5)))
    return out


def _perturbed():
    return matrix_from_rpy(np.radians([-114.6, 3.3, 40.4])), T_TRUE + [0.004, -0.003, 0.02]


def test_exact_lines_give_the_exact_pose_from_a_perturbed_start():
    R0, t0 = _perturbed()
    fit = refine_pose_on_edges(_edges(R_TRUE, T_TRUE), CAMERA, R0, t0)
    assert np.abs(fit.t - T_TRUE).max() < 1e-8
    assert np.abs(fit.R - R_TRUE).max() < 1e-9
    assert fit.kept.all() and np.abs(fit.edge_offsets_px).max() < 1e-6


def test_line_noise_gives_a_pose_error_of_the_expected_order():
    rng = np.random.default_rng(4)
    errs = []
    for _ in range(20):
        fit = refine_pose_on_edges(_edges(R_TRUE, T_TRUE, 0.1, rng), CAMERA, *_perturbed())
        errs.append(np.linalg.norm(fit.t - T_TRUE))
    # 24 edges at 0.1 px; 0.1 px at 3.1 m and f = 1750 px is 0.18 mm laterally: depth worse.
    assert 1e-5 < np.sqrt(np.mean(np.square(errs))) < 3e-3


def test_an_edge_far_off_its_line_is_dropped():
    edges = _edges(R_TRUE, T_TRUE)
    bad = edges[5]
    edges[5] = EdgeObs(bad.target, bad.ends_m, bad.normal, bad.offset + 6.0, bad.sigma_px, bad.length_px)
    fit = refine_pose_on_edges(edges, CAMERA, *_perturbed())
    assert not fit.kept[5] and fit.kept.sum() == len(edges) - 1
    assert np.abs(fit.t - T_TRUE).max() < 1e-6


def test_points_without_edges_join_the_solve():
    # One cube's edges alone leave depth weakly fixed; exact points of the other cube fix it.
    edges = [e for e in _edges(R_TRUE, T_TRUE) if e.target == "a"]
    X = np.array(list(dict(_cube_points())["b"].values()))
    uv = CAMERA.project_pose(X, R_TRUE, T_TRUE)
    fit = refine_pose_on_edges(edges, CAMERA, *_perturbed(), points_m=X, points_px=uv,
                               points_sigma_px=np.full(len(X), 0.05))
    assert np.abs(fit.t - T_TRUE).max() < 1e-7


def test_the_jacobian_is_the_residuals_derivative():
    """The exact Jacobian against central differences of the residuals, under the same
    left-multiplied rotation update (edges and a free point)."""
    import cv2
    edges = _edges(R_TRUE, T_TRUE, 0.1, np.random.default_rng(3))
    prob = model_refine._Problem(edges, np.array([[0.1, 0.2, 0.3]]), np.array([[900.0, 500.0]]), np.array([0.3]), K)
    R, t = _perturbed()
    keep = np.ones(len(edges), bool)
    keep[4] = False
    _, J = prob.linearise(R, t, keep)
    h = 1e-7
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        plus = prob.linearise(cv2.Rodrigues(d[:3])[0] @ R, t + d[3:], keep)[0]
        minus = prob.linearise(cv2.Rodrigues(-d[:3])[0] @ R, t - d[3:], keep)[0]
        np.testing.assert_allclose(J[:, k], (plus - minus) / (2 * h), rtol=1e-5, atol=1e-4 * np.abs(J).max())


def test_two_long_lines_steady_the_pose_that_short_edges_leave_loose():
    """Seen obliquely along the vessel (the study's set-up), the two cubes' visible edges
    leave the rotation and the depth loose; two long straight edges along the hull (a sheer
    line, ~600 px each) steady them: with the same noise at the ends of every image edge,
    the errors over many draws fall (rotation by ~25 %, depth by ~10 % in this idealised
    model of independent errors; on the compressed benchmark clips, whose errors are not
    independent, the per-frame translation error falls by 20-30 %)."""
    import cv2
    from vesselmotion.synth.presets import look_at
    from vesselmotion.targets import Target
    from vesselmotion.vision.cuboid import target_view
    rng = np.random.default_rng(5)
    T_cv = look_at((2.0, -2.1, 1.35), (0.05, 0.0, 0.10))
    R, t = T_cv[:3, :3], T_cv[:3, 3]
    cubes = [Target(f"cube{i}", "cuboid", cuboid_corners(np.full(3, 0.08), np.array([x, 0.0, 0.1]), np.zeros(3)),
                    size_m=np.full(3, 0.08), position_m=np.array([x, 0.0, 0.1]), rpy_deg=np.zeros(3))
             for i, x in enumerate((0.7, -0.6))]
    sheer = np.array([[-1.2, -0.2, 0.1], [0.43, -0.2, 0.1], [1.3, -0.04, 0.1]])
    noise = 0.05

    def edge(name, ends):
        Pc = ends @ R.T + t
        uv = np.column_stack([K[0, 0] * Pc[:, 0] / Pc[:, 2] + K[0, 2], K[1, 1] * Pc[:, 1] / Pc[:, 2] + K[1, 2]])
        n, _ = _line(uv[0], uv[1])
        # Each end of the image edge off by its own draw: the line's offset and direction err.
        n, d = _line(uv[0] + n * rng.normal(0, noise), uv[1] + n * rng.normal(0, noise))
        return EdgeObs(name, ends, n, d, noise / model_refine.LINE_SIGMA_SCALE, float(np.linalg.norm(uv[1] - uv[0])))

    seen = [(c, target_view(c, R, t).edges) for c in cubes]
    assert all(len(e) == 9 for _, e in seen)
    R0, t0 = matrix_from_rpy(np.radians([0.2, -0.1, 0.3])) @ R, t + [0.002, -0.002, 0.01]
    err = {False: [], True: []}
    for _ in range(200):
        edges = [edge(c.name, np.array([c.points_m[a], c.points_m[b]])) for c, es in seen for a, b in es]
        long = [edge("sheer", sheer[[i, i + 1]]) for i in (0, 1)]
        for with_sheer in (False, True):
            fit = refine_pose_on_edges(edges + (long if with_sheer else []), CAMERA, R0, t0, outlier_px=10.0)
            err[with_sheer].append(np.r_[cv2.Rodrigues(fit.R @ R.T)[0].ravel(), fit.t - t])
    sd = {k: np.std(v, axis=0) for k, v in err.items()}
    assert np.all(sd[True][:3] < 0.85 * sd[False][:3]), sd
    assert sd[True][5] < 0.95 * sd[False][5], sd


def test_too_little_to_fix_a_pose_is_refused():
    with pytest.raises(ValueError, match="cannot fix a pose"):
        refine_pose_on_edges(_edges(R_TRUE, T_TRUE)[:2], CAMERA, R_TRUE, T_TRUE)


@pytest.mark.parametrize("option", [{"model_refine": True}, {"still": True}])
def test_the_tracker_option_follows_the_truth(small_clip, option):
    from vesselmotion.formats.camera import read_camera
    from vesselmotion.formats.motions import read_motions
    from vesselmotion.formats.seed import read_seed
    from vesselmotion.formats.vessel import read_vessel
    from vesselmotion.ingest.pipeline import measure_source, series_from_records
    from vesselmotion.ingest.sources import open_source
    from vesselmotion.vision.tracker import TrackerConfig

    cam, vessel = read_camera(small_clip.camera), read_vessel(small_clip.vessel)
    with open_source(small_clip.video) as src:
        rec = measure_source(src, cam, vessel, read_seed(small_clip.seed), TrackerConfig(**option))
    assert all(r.status == "ok" for r in rec)
    err = series_from_records(rec).motions - read_motions(small_clip.truth).motions
    rmse = np.sqrt(np.mean(err**2, axis=0))
    assert np.all(rmse[:3] < 3e-3) and np.all(rmse[3:] < 0.15)  # half HD, 2 s


def test_contrast_weighting_lets_strong_edges_outvote_a_weak_edge_moved_by_its_background():
    """One low-contrast edge (5 grey levels/px) is off its true line by 0.1 px, as a textured
    background beside a dark silhouette moves it; the others (50) are exact. Weighted by
    their fits alone (all equally tight) the weak edge pulls the pose; with ``contrast_px``
    its systematic uncertainty (1 / 5 px against 1 / 50) leaves the pose almost at the truth."""
    edges = [e for e in _edges(R_TRUE, T_TRUE) if e.target == "a"]
    weak = 3
    edges = [EdgeObs(e.target, e.ends_m, e.normal, e.offset + (0.1 if k == weak else 0.0), e.sigma_px, e.length_px,
                     5.0 if k == weak else 50.0) for k, e in enumerate(edges)]
    plain = refine_pose_on_edges(edges, CAMERA, *_perturbed())
    weighted = refine_pose_on_edges(edges, CAMERA, *_perturbed(), contrast_px=1.0)
    err_plain = np.linalg.norm(plain.t - T_TRUE)
    err_weighted = np.linalg.norm(weighted.t - T_TRUE)
    assert err_plain > 5e-4  # 0.1 px on one of 12 edges: ~1 mm at 3.1 m, mostly in depth
    assert err_weighted < 0.1 * err_plain
    # Edges of equal contrast keep their relative weights: the same pose as without it.
    same = [EdgeObs(e.target, e.ends_m, e.normal, e.offset, e.sigma_px, e.length_px, 50.0) for e in edges]
    a = refine_pose_on_edges(same, CAMERA, *_perturbed())
    b = refine_pose_on_edges(same, CAMERA, *_perturbed(), contrast_px=1.0)
    assert np.linalg.norm(a.t - b.t) < 1e-9
    with pytest.raises(ValueError, match="contrast_px"):
        refine_pose_on_edges(same, CAMERA, *_perturbed(), contrast_px=-1.0)
