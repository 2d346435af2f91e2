"""`bench verification` (the study's static tests) on a few poses, against the renderer's truth.

The full 1080p run is the command itself; here a close camera at 960x540 keeps the cube
large enough while the file stays fast. The truth is what the renderer drew (its
truth.csv), and the study's figures are the ones quoted in issue 4.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from vesselmotion.bench.verification import (
    CaseResult,
    ImageResult,
    SolverReport,
    StaticCase,
    VerificationSetup,
    case_results,
    format_report,
    in_frame,
    measure_image,
    run_verification,
    static_cases,
    verification_scene,
)
from vesselmotion.cli import main
from vesselmotion.formats.motions import read_motions
from vesselmotion.motion.series import DOFS
from vesselmotion.synth.presets import single_cube_scene
from vesselmotion.vision.detect_cuboid import DetectConfig, LabellingConfig
from vesselmotion.vision.pose import SolverConfig
from vesselmotion.vision.tracker import TrackerConfig

SOLVERS = {"sqpnp": SolverConfig(method="sqpnp"), "posit": SolverConfig(method="posit", refine=False),
           "sqpnp + edge refinement": TrackerConfig(solver=SolverConfig(method="sqpnp"), model_refine=True)}
#: A close camera aimed at the cube: only small moves are rendered here.
SMALL = VerificationSetup(resolution_wh=(960, 540), distance_m=1.2, aim_m=(0.0, 0.0, 0.0), seed=3)


def test_the_cases_are_the_studys_tables():
    cases = static_cases()
    assert len(cases) == 3 * 5 + 3 * 3
    surge = [c for c in cases if c.dof == "surge"]
    assert [abs(c.true_value) for c in surge] == pytest.approx([0.010, 0.050, 0.150, 0.500, 1.500])
    assert [c.study_percent for c in surge] == [9.80, 4.90, 0.95, 0.28, 0.50]
    assert [c.study_percent for c in cases if c.dof == "heave"] == [50.10, 8.26, 1.03, 0.04, 0.21]
    assert all(c.study_percent is None for c in cases if c.dof == "sway")
    assert [c.study_percent for c in cases if c.dof == "pitch"] == [3.00, 1.23, 0.18]
    yaw = [c for c in cases if c.dof == "yaw"]
    assert [abs(c.true_value) for c in yaw] == [15.0, 30.0, 45.0]
    assert all(np.count_nonzero(c.pose) == 1 for c in cases)
    assert static_cases((), ()) == ()
    assert static_cases((0.02,), ())[0].study_percent is None  # not one of the study's magnitudes


def test_the_bench_camera_keeps_the_cube_in_view_where_the_plain_scene_does_not():
    poses = np.vstack([np.zeros(6)] + [c.pose for c in static_cases()])
    assert in_frame(verification_scene(VerificationSetup()), poses).all()
    # single_cube_scene aims at the cube from 3 m: lifted by 1.5 m it leaves the 1080p frame.
    lifted = np.array([[0, 0, 0, 0, 0, 0], [0, 0, 1.5, 0, 0, 0]], float)
    assert in_frame(single_cube_scene((1920, 1080)), lifted).tolist() == [True, False]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("verification")
    cases = [StaticCase("surge", -0.050, 4.90), StaticCase("yaw", 15.0, 0.40)]
    return folder, cases, run_verification(SMALL, folder, SOLVERS, cases)


def test_a_few_poses_are_measured_close_to_the_renderers_truth(small_run):
    folder, cases, reports = small_run
    truth = read_motions(folder / "truth.csv").motions
    assert truth.shape == (3, 6)
    assert np.allclose(truth[0], 0) and np.allclose(truth[1:], [c.pose for c in cases])
    assert [r.label for r in reports] == list(SOLVERS)
    for rep in reports:
        assert rep.reference.status == "ok" and rep.reference_error is not None
        assert [r.case for r in rep.cases] == cases
        for r, true in zip(rep.cases, truth[1:]):
            assert r.status == "ok" and r.in_frame and r.n_points >= 6
            err = r.measured - true
            assert np.all(np.abs(err[:3]) < 0.005) and np.all(np.abs(err[3:]) < 0.5), (rep.label, err)
            assert r.error == pytest.approx(err[r.case.axis])
            assert r.error_percent == pytest.approx(100 * abs(err[r.case.axis]) / abs(r.case.true_value))
            xt_m, xt_deg = r.crosstalk()
            others = np.delete(np.abs(r.measured), r.case.axis)
            assert max(xt_m, xt_deg) in others and xt_m < 0.005 and xt_deg < 0.5


def test_the_table_prints_both_solvers_beside_the_study(small_run):
    _, _, reports = small_run
    text = format_report(reports, SMALL)
    assert "solver sqpnp" in text and "solver posit" in text and "solver sqpnp + edge refinement" in text
    rows = [line for line in text.splitlines() if line.startswith(("surge", "yaw"))]
    assert len(rows) == 2 * len(SOLVERS) and all(line.endswith("ok") for line in rows)
    assert all("4.90" in line for line in rows if line.startswith("surge"))
    assert all("0.40" in line for line in rows if line.startswith("yaw"))
    assert "target |error| of rotations <= 0.05 deg" in text


def test_a_refused_detection_is_a_failed_row_never_a_number():
    scene = verification_scene(SMALL)
    blank = np.full((540, 960), 90, np.uint8)
    detect = DetectConfig(labelling=LabellingConfig(viewing_side="starboard bow"))
    results = measure_image(blank, scene.camera, scene.vessel, SOLVERS, detect)
    assert {r.status for r in results.values()} == {"refused"}
    assert all(r.T_cam_from_vessel is None and "no cube found" in r.reason for r in results.values())
    assert measure_image(None, scene.camera, scene.vessel, SOLVERS, detect)["sqpnp"].status == "decode_error"

    case = StaticCase("heave", 0.010, 50.10)
    ref = ImageResult("ok", np.eye(4), 7, 0.1)
    (row,) = case_results([case], [ref, results["sqpnp"]])
    assert row.measured is None and row.error is None and row.error_percent is None
    assert row.crosstalk() == (None, None)
    (orphan,) = case_results([case], [results["sqpnp"], ref])  # no reference: nothing is measured
    assert orphan.status == "no_reference" and orphan.measured is None
    text = format_report([SolverReport("sqpnp", ref, (row,))], SMALL)
    line = next(s for s in text.splitlines() if s.startswith("heave"))
    assert "FAILED" in line and "refused" in line and "mm" not in line.split("+10 mm", 1)[1]
    assert "0 rows, 1 failed -> NOT met" in text


def test_no_cases_give_an_empty_table():
    ref = ImageResult("ok", np.eye(4), 7, 0.1)
    assert case_results([], [ref]) == []
    with pytest.raises(ValueError, match="one result per case"):
        case_results([StaticCase("yaw", 15.0)], [ref])
    text = format_report([SolverReport("sqpnp", ref, ())], SMALL)
    assert "target" not in text and "solver sqpnp" in text


def test_the_command_is_registered():
    out = CliRunner().invoke(main, ["bench", "verification", "--help"])
    assert out.exit_code == 0 and "static tests" in out.output and "+edges" in out.output and "+still" in out.output
    assert "+plate" in out.output and "--background" in out.output


def test_the_still_image_settings_measure_a_static_test_and_weigh_edges_by_their_contrast(tmp_path, monkeypatch):
    """The '+still' row (TrackerConfig.still): the edge refinement runs with every measured
    line's contrast (its peak gradient) and the still-image contrast term, and the 10 mm
    surge of the close set-up comes out within 0.5 mm of the renderer's truth."""
    from vesselmotion.vision import model_refine, tracker

    seen = []
    real = model_refine.refine_pose_on_edges

    def spy(edges, *args, **kwargs):
        seen.append(([e.strength for e in edges], kwargs.get("contrast_px")))
        return real(edges, *args, **kwargs)

    monkeypatch.setattr(tracker, "refine_pose_on_edges", spy)
    still = {"still": TrackerConfig(solver=SolverConfig(method="sqpnp"), still=True)}
    (rep,) = run_verification(SMALL, tmp_path, still, [StaticCase("surge", -0.010, 9.80)])
    row = rep.cases[0]
    assert rep.reference.status == "ok" and row.status == "ok", (row.status, row.reason)
    assert abs(row.error) < 5e-4
    assert seen and all(c == tracker.STILL_CONTRAST_PX for _, c in seen)
    assert all(np.isfinite(s).all() and min(s) > 1.0 for s, _ in seen)  # grey levels per pixel


def test_a_plate_row_renders_the_floor_without_the_cube_once_and_measures_against_it(tmp_path, monkeypatch):
    """The '+plate' row: a background plate (the scene rendered without the cube, its own
    sensor noise, averaged over as many frames as a pose has) reaches the tracker, the 10 mm
    surge comes out within 0.5 mm of the renderer's truth, and a second run re-uses it."""
    from vesselmotion.bench import verification
    from vesselmotion.vision import tracker

    setup = replace(SMALL, frames_per_pose=2)
    seen = []
    real = tracker.measure_cuboid_edges

    def spy(*args, **kwargs):
        seen.append(kwargs.get("background"))
        return real(*args, **kwargs)

    monkeypatch.setattr(tracker, "measure_cuboid_edges", spy)
    solvers = {"refined": TrackerConfig(solver=SolverConfig(method="sqpnp"), model_refine=True),
               "plate": TrackerConfig(solver=SolverConfig(method="sqpnp"), model_refine=True)}
    reps = run_verification(setup, tmp_path, solvers, [StaticCase("surge", -0.010, 9.80)], with_plate=["plate"])
    row = reps[1].cases[0]
    assert row.status == "ok" and abs(row.error) < 5e-4, (row.status, row.reason, row.error)
    plates = [b for b in seen if b is not None]
    assert plates and len(plates) < len(seen)  # the plain row measured without one
    # The plate is the floor alone: where the cube stands in the first frame, it is not.
    frame0 = cv2.imread(str(tmp_path / "image_0000.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32)
    assert plates[0].shape == frame0.shape
    assert np.abs(plates[0] - frame0).max() > 20 and np.median(np.abs(plates[0] - frame0)) < 3
    stamp = tmp_path / "plate" / "plate-params.json"
    first = stamp.stat().st_mtime_ns
    run_verification(setup, tmp_path, {"plate": solvers["plate"]}, [StaticCase("surge", -0.010, 9.80)],
                     with_plate=["plate"])
    assert stamp.stat().st_mtime_ns == first
    with pytest.raises(ValueError, match="with_plate names"):
        run_verification(setup, tmp_path, solvers, [StaticCase("surge", -0.010)], with_plate=["nope"])
    assert verification.PLATE_FRAME_INDEX > 10 * setup.frames_per_pose


def test_an_unknown_solver_suffix_is_refused_with_its_name(tmp_path):
    out = CliRunner().invoke(main, ["bench", "verification", "--solvers", "sqpnp+magic", "--workdir", str(tmp_path)])
    assert out.exit_code == 2 and "sqpnp+magic" in out.output and "--solvers" in out.output


def test_case_results_report_the_largest_cross_talk():
    case = StaticCase("pitch", 30.0)
    measured = np.array([0.001, -0.003, 0.0005, 0.02, 30.1, -0.04])
    r = CaseResult(case, "ok", measured)
    assert r.error == pytest.approx(0.1) and r.error_percent == pytest.approx(0.1 / 30 * 100)
    assert r.crosstalk() == pytest.approx((0.003, 0.04))


def test_a_still_pose_seen_in_several_frames_is_their_mean_pose():
    from vesselmotion.bench.verification import ImageResult, mean_result
    from vesselmotion.motion.rotations import matrix_from_rpy

    def result(x_m, yaw_deg):
        T = np.eye(4)
        T[:3, :3] = matrix_from_rpy(np.radians([0.0, 0.0, yaw_deg]))
        T[:3, 3] = [x_m, 0.0, 3.0]
        return ImageResult("ok", T, 7, 0.1)

    mean = mean_result([result(0.001, 0.1), result(0.002, 0.2), result(0.003, 0.3)])
    assert mean.T_cam_from_vessel[:3, 3] == pytest.approx([0.002, 0.0, 3.0])
    # Hand value: the chordal mean of three rotations about one axis is the middle angle.
    assert np.degrees(np.arctan2(mean.T_cam_from_vessel[1, 0], mean.T_cam_from_vessel[0, 0])) == pytest.approx(0.2)
    failed = ImageResult("refused", reason="detection: no cube")
    assert mean_result([result(0.0, 0.0), failed, failed]).status == "refused"
    assert "2 of 3 frames failed" in mean_result([result(0.0, 0.0), failed, failed]).reason
    assert mean_result([result(0.0, 0.0), result(0.0, 0.0), failed]).status == "ok"


def test_a_pose_the_detector_cannot_label_is_measured_from_an_operators_seed(tmp_path):
    """Pitched 45 deg, the lone cube shows two faces that fit two labellings equally: the
    detector refuses (a failed row), and with seeding on the row is measured from an
    operator's clicks, close to the truth, and says it was seeded."""
    case = [StaticCase("pitch", 45.0, 0.18)]
    solvers = {"sqpnp": SolverConfig(method="sqpnp"),
               "edges": TrackerConfig(solver=SolverConfig(method="sqpnp"), model_refine=True)}
    plain = run_verification(replace(SMALL, seed_refused=False), tmp_path / "a", solvers, case)
    assert all(r.cases[0].status == "refused" and "ambiguous" in r.cases[0].reason for r in plain)
    both = run_verification(SMALL, tmp_path / "b", solvers, case)
    for rep in both:  # the refinement too: it does not run in the seed's wide search
        row = rep.cases[0]
        assert row.status == "seeded" and abs(row.error) < 0.5, (rep.label, row.status, row.reason)
        assert rep.reference.status == "ok" and not rep.reference.seeded  # the reference was found unaided
    seeded = both[0]
    text = format_report([seeded], SMALL)
    assert next(s for s in text.splitlines() if s.startswith("pitch")).endswith("seeded")
    assert "operator's seed" in text


def test_the_edge_refinement_measures_the_seeded_45_degree_pitch(tmp_path):
    """At the bench's own set-up (1080p, render seed 3), a seeded pitch of 45 deg measured
    with the model-based refinement: the seed's wide first search catches neighbouring edges,
    and a pose laid onto those was lost (the refinement now waits for the narrow searches)."""
    edges = {"edges": TrackerConfig(solver=SolverConfig(method="sqpnp"), model_refine=True)}
    (rep,) = run_verification(VerificationSetup(seed=3), tmp_path, edges, [StaticCase("pitch", 45.0, 0.18)])
    row = rep.cases[0]
    assert row.status == "seeded" and abs(row.error) < 0.2, (row.status, row.reason)


def test_a_cube_raised_to_the_cameras_height_is_measured_beside_its_top_sliver(tmp_path):
    """Heaved 1.5 m at the bench's set-up, the cube's top face turns to the camera by cos
    0.07: a 2.5-4 px sliver along the sides' top edges, too thin to be measured as a face.
    Measuring those edges as if nothing were beside them put corners 0.3-0.7 px off and
    every solver reported "ok" with 6.5-10.6 mm of cross-talk; skipping the points beside
    the sliver left 3 corners, a gap. The two-step fit measures them: every solver is
    within the issue's 0.1 % (1.5 mm) on the moved axis, one image alone, with cross-talk
    well under what a wrong frame has (5 mm, 0.5 deg)."""
    (case,) = [c for c in static_cases() if c.dof == "heave" and c.true_value == 1.5]
    for rep in run_verification(VerificationSetup(), tmp_path, SOLVERS, [case]):
        row = rep.cases[0]
        assert rep.reference.status == "ok"
        assert row.status == "ok", (rep.label, row.status, row.reason)
        assert row.n_points >= 6
        assert row.error_percent < 0.1, (rep.label, row.error)
        mm, deg = row.crosstalk()
        assert mm < 2e-3 and deg < 0.2, (rep.label, mm, deg)


@pytest.mark.parametrize("heave_m", [1.4, 1.55, 1.6])
def test_as_the_top_face_thins_away_a_pose_is_measured_or_a_gap_never_wrong(tmp_path, heave_m):
    """Raised from 1.4 to 1.6 m the top face turns from cos 0.10 to 0.03: a sliver from ~4 px
    down to ~1 px. While the two steps can be told apart the pose is measured (within the
    0.1 % target on the moved axis at 1.4 m); once they merge the frame is a gap. Never an
    ``ok`` with a wrong frame's error (5 mm, 0.5 deg)."""
    case = StaticCase("heave", heave_m)
    for rep in run_verification(VerificationSetup(), tmp_path, SOLVERS, [case]):
        row = rep.cases[0]
        if row.status == "ok":
            mm, deg = row.crosstalk()
            assert abs(row.error) < 5e-3 and mm < 5e-3 and deg < 0.5, (rep.label, row.error, mm, deg)
        else:
            assert heave_m > 1.5 and row.status == "lost" and "a pose needs" in row.reason, (rep.label, row.status)
        if heave_m == 1.4:
            assert row.status == "ok" and row.error_percent < 0.1, (rep.label, row.status, row.error)


def test_the_stills_blur_before_pixel_integration_unless_asked_not_to(tmp_path):
    assert VerificationSetup().supersample == 2
    assert "2x2 sub-pixels" in VerificationSetup().describe()
    assert "blur applied to the integrated pixels" in VerificationSetup(supersample=1).describe()
    for bad in (0, 9, True):
        with pytest.raises(ValueError, match="supersample"):
            VerificationSetup(supersample=bad)
    result = CliRunner().invoke(main, ["bench", "verification", "--supersample", "0", "--workdir", str(tmp_path)])
    assert result.exit_code == 2 and "--supersample" in result.output


def test_an_averaged_pose_reports_its_standard_error_and_a_row_its_noise():
    """Hand values: frames 1, 2, 3 mm apart along camera x and 0.1/0.2/0.3 deg about camera z
    have a standard deviation of 1 mm and 0.1 deg, so their means' standard errors are
    1/sqrt(3) mm and 0.1/sqrt(3) deg; a row combines the case's and the reference's."""
    from vesselmotion.bench.verification import mean_result
    from vesselmotion.motion.rotations import matrix_from_rpy

    def frames(x0_m, yaw0_deg):
        out = []
        for k in (1, 2, 3):
            T = np.eye(4)
            T[:3, :3] = matrix_from_rpy(np.radians([0.0, 0.0, yaw0_deg + 0.1 * k]))
            T[:3, 3] = [x0_m + 0.001 * k, 0.0, 3.0]
            out.append(ImageResult("ok", T, 7, 0.1))
        return out

    ref, moved = mean_result(frames(0.0, 0.0)), mean_result(frames(0.010, 0.0))
    for mean in (ref, moved):
        assert np.sort(mean.sem[:3])[-1] == pytest.approx(0.001 / np.sqrt(3), rel=1e-3)
        assert np.sort(mean.sem[:3])[:2] == pytest.approx([0.0, 0.0], abs=1e-5)
        assert np.sort(mean.sem[3:])[-1] == pytest.approx(0.1 / np.sqrt(3), rel=1e-3)
    assert mean_result(frames(0.0, 0.0)[:1]).sem is None  # one image: no spread to measure
    axis = int(np.argmax(ref.sem[:3]))
    case = StaticCase(DOFS[axis], 0.010)
    (row,) = case_results([case], [ref, moved])
    assert row.noise == pytest.approx(np.sqrt(2) * 0.001 / np.sqrt(3), rel=1e-3)
    text = format_report([SolverReport("sqpnp", ref, (row,))], SMALL)
    line = next(s for s in text.splitlines() if s.startswith(case.dof))
    assert f"±{np.sqrt(2) / np.sqrt(3):.3f}" in line
    assert f"sensor noise of the means, 1 sigma: up to {np.sqrt(2) / np.sqrt(3):.3f} mm" in text
    (single,) = case_results([case], [frames(0.0, 0.0)[0], frames(0.010, 0.0)[0]])
    assert single.noise is None


def test_the_floor_beside_the_cube_can_be_plain(tmp_path):
    from vesselmotion.synth.background import surface_image

    def floor_spread(setup):
        img = surface_image(verification_scene(setup), setup.seed)[..., 1]
        return float(img[img.shape[0] // 2:, :].std())  # the lower half of the frame is floor

    textured, plain = floor_spread(SMALL), floor_spread(replace(SMALL, floor_texture=0.0))
    assert textured > 2.0 and plain < 1e-3
    assert "plain floor" in replace(SMALL, floor_texture=0.0).describe()
    with pytest.raises(ValueError, match="floor_texture"):
        replace(SMALL, floor_texture=1.0)
    out = CliRunner().invoke(main, ["bench", "verification", "--floor-texture", "1.5", "--workdir", str(tmp_path)])
    assert out.exit_code != 0 and "--floor-texture" in out.output
