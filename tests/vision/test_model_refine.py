"""Model-based refinement on edge lines: exact lines give the exact pose; noise and outliers."""

import numpy as np
import pytest

from vesselmotion.motion.rotations import matrix_from_rpy
from vesselmotion.targets import CUBOID_EDGES, cuboid_corners
from vesselmotion.vision.camera import CameraModel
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


def test_too_little_to_fix_a_pose_is_refused():
    with pytest.raises(ValueError, match="cannot fix a pose"):
        refine_pose_on_edges(_edges(R_TRUE, T_TRUE)[:2], CAMERA, R_TRUE, T_TRUE)


def test_the_tracker_option_follows_the_truth(small_clip):
    from vesselmotion.formats.camera import read_camera
    from vesselmotion.formats.motions import read_motions
    from vesselmotion.formats.seed import read_seed
    from vesselmotion.formats.vessel import read_vessel
    from vesselmotion.ingest.pipeline import measure_source, series_from_records
    from vesselmotion.ingest.sources import open_source
    from vesselmotion.vision.tracker import TrackerConfig

    cam, vessel = read_camera(small_clip.camera), read_vessel(small_clip.vessel)
    with open_source(small_clip.video) as src:
        rec = measure_source(src, cam, vessel, read_seed(small_clip.seed), TrackerConfig(model_refine=True))
    assert all(r.status == "ok" for r in rec)
    err = series_from_records(rec).motions - read_motions(small_clip.truth).motions
    rmse = np.sqrt(np.mean(err**2, axis=0))
    assert np.all(rmse[:3] < 3e-3) and np.all(rmse[3:] < 0.15)  # half HD, 2 s
