"""``vesselmotion process`` end to end on a rendered clip, judged against its truth."""

import numpy as np
from click.testing import CliRunner

from vesselmotion.analysis.accuracy import errors_against_truth
from vesselmotion.cli import main
from vesselmotion.formats.motions import read_motions


def _run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def _common(clip):
    return ["--camera", str(clip.camera), "--vessel", str(clip.vessel), "--seed", str(clip.seed)]


def test_process_reaches_millimetres_against_truth(small_clip, tmp_path):
    out = tmp_path / "motions.csv"
    res = _run(["process", str(small_clip.video), *_common(small_clip), "--out", str(out), "--quiet"])
    assert res.exit_code == 0, res.output
    assert "50 frames" in res.output and "50 measured" in res.output
    measured = read_motions(out)
    truth = read_motions(small_clip.truth)
    e = errors_against_truth(measured, truth)
    assert e.n_compared == 50
    # Half-HD clip: the cubes are 20 px wide, a quarter of the full-HD pixel count along
    # their edges; the full-HD targets (1 mm, 0.1 deg) are shown by `vesselmotion bench
    # accuracy`. Here three times them still separates a working engine from a broken one
    # (a pixel-level corner finder, as in the study, gives ~10 mm).
    for dof in ("surge", "sway", "heave"):
        assert e.rmse[dof] < 3.0, e.rmse
    for dof in ("roll", "pitch", "yaw"):
        assert e.rmse[dof] < 0.3, e.rmse
    # Motions are relative to the first frame: exactly zero there.
    assert np.all(measured.motions[0] == 0)


def test_process_with_the_still_image_settings_follows_the_truth(small_clip, tmp_path):
    out = tmp_path / "still.csv"
    res = _run(["process", str(small_clip.video), *_common(small_clip), "--out", str(out), "--quiet", "--still",
                "--end", "1.0"])
    assert res.exit_code == 0, res.output
    e = errors_against_truth(read_motions(out), read_motions(small_clip.truth))
    assert e.n_compared >= 25
    assert all(e.rmse[d] < 3.0 for d in ("surge", "sway", "heave")), e.rmse
    assert all(e.rmse[d] < 0.3 for d in ("roll", "pitch", "yaw")), e.rmse
    assert "--still" in _run(["process", "--help"]).output


def test_process_posit_json_prototype(small_clip, tmp_path):
    out = tmp_path / "motions.json"
    res = _run(["process", str(small_clip.video), *_common(small_clip), "--out", str(out), "--quiet",
                "--solver", "posit", "--format", "json", "--prototype", "--end", "0.5"])
    assert res.exit_code == 0, res.output
    series = read_motions(out)
    assert len(series) in (12, 13)
    assert "prototype" in str(series.meta.get("scale"))
    truth = read_motions(small_clip.truth)
    # Prototype (1:100 Froude): lengths x 100, times x 10.
    assert series.t_s[1] == np.float64(truth.t_s[1] * 10)
    amp_measured = np.nanmax(np.abs(series.motions[:, 1]))
    amp_truth = np.nanmax(np.abs(truth.motions[:13, 1])) * 100
    assert abs(amp_measured - amp_truth) < 0.02 * 100 + 0.1 * amp_truth


def test_bad_inputs_fail_with_one_line(small_clip, tmp_path):
    bad = tmp_path / "camera.json"
    bad.write_text('{"image_size": [960, 540], "camera_matrix": [[1, 0], [0, 1]], "dist_coeffs": []}')
    res = CliRunner().invoke(main, ["process", str(small_clip.video), "--camera", str(bad), "--vessel",
                                    str(small_clip.vessel), "--seed", str(small_clip.seed), "--out",
                                    str(tmp_path / "m.csv")])
    assert res.exit_code == 2
    assert "camera.json" in res.output and "camera_matrix" in res.output
    assert len(res.output.strip().splitlines()) == 1
    res = CliRunner().invoke(main, ["process", str(tmp_path / "missing.mp4"), *_common(small_clip),
                                    "--out", str(tmp_path / "m.csv")])
    assert res.exit_code != 0 and "missing.mp4" in res.output
    assert not (tmp_path / "m.csv").exists()


def test_unaided_process_needs_and_uses_the_viewing_side(small_clip, tmp_path):
    base = ["process", str(small_clip.video), "--camera", str(small_clip.camera), "--vessel",
            str(small_clip.vessel), "--out", str(tmp_path / "m.csv"), "--quiet", "--end", "0.4"]
    # Two identical cubes are symmetric under a half-turn: without a seed or a viewing side
    # the labelling is ambiguous and must be refused, not guessed.
    refused = CliRunner().invoke(main, base)
    assert refused.exit_code == 2 and "viewing" in refused.output.lower()
    ok = CliRunner().invoke(main, base + ["--viewing-side", "starboard"])
    assert ok.exit_code == 0, ok.output
    measured = read_motions(tmp_path / "m.csv")
    e = errors_against_truth(measured, read_motions(small_clip.truth))
    assert e.n_compared == len(measured) == 10
    assert max(e.rmse[d] for d in ("surge", "sway", "heave")) < 3.0


def test_smoothed_copy_is_written_beside_the_raw_file(small_clip, tmp_path):
    out = tmp_path / "m.csv"
    res = _run(["process", str(small_clip.video), *_common(small_clip), "--out", str(out), "--quiet",
                "--end", "0.6", "--smooth", "6.5"])
    assert res.exit_code == 0, res.output
    raw, smooth = read_motions(out), read_motions(tmp_path / "m.smoothed.csv")
    assert len(raw) == len(smooth) and "smoothing" not in raw.meta and "RTS" in smooth.meta["smoothing"]
    assert not np.array_equal(raw.motions, smooth.motions)


def test_process_with_a_background_plate_measures_a_still_scene(tmp_path):
    """A still cube on a textured floor, and the floor filmed without it: `--background`
    measures every frame, the still cube stays within 0.5 mm and 0.05 deg of the reference
    frame, and a plate of another size is refused by the option's name."""
    from dataclasses import replace

    import cv2

    from vesselmotion.bench.verification import VerificationSetup, verification_scene
    from vesselmotion.synth.render import RenderOptions
    from vesselmotion.synth.writer import render_static

    setup = VerificationSetup(resolution_wh=(960, 540), distance_m=1.2, aim_m=(0.0, 0.0, 0.0), seed=3)
    scene = verification_scene(setup)
    render_static(scene, np.zeros((4, 6)), tmp_path / "still", RenderOptions(seed=3))
    render_static(replace(scene, bodies=()), np.zeros((3, 6)), tmp_path / "plate", RenderOptions(seed=4))
    base = ["process", str(tmp_path / "still" / "image_*.png"), "--fps", "1", "--camera",
            str(tmp_path / "still" / "camera.json"), "--vessel", str(tmp_path / "still" / "vessel.json"),
            "--viewing-side", setup.viewing_side, "--quiet"]
    out = tmp_path / "m.csv"
    res = _run([*base, "--out", str(out), "--background", str(tmp_path / "plate" / "image_*.png")])
    assert res.exit_code == 0, res.output
    assert "4 measured" in res.output
    m = read_motions(out)
    assert np.abs(m.motions[:, :3]).max() < 5e-4 and np.abs(m.motions[:, 3:]).max() < 0.05
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((100, 200), np.uint8))
    res = CliRunner().invoke(main, [*base, "--out", str(tmp_path / "x.csv"), "--background", str(small)])
    assert res.exit_code == 2 and "--background" in res.output and "200x100 px" in res.output
    assert not (tmp_path / "x.csv").exists()
