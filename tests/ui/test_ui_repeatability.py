"""The Analysis › Repeatability tab in a real browser (see conftest.py).

The truth is built here: three runs of one broadband motion (all six DOFs), each run
starting a known whole number of frames later or earlier in the motion, with its own
known constant offsets and seeded white noise. Once aligned, two runs differ by their
offsets and noise only, so the RMSE of every pair, and the resolution (their mean, the
source study's Table 7), follow with numpy from the stored values and the known shifts,
without the code under test.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from analysis_support import broadband
from playwright.sync_api import expect

from conftest import UiServer, shot
from ui_store import store_recording

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
FS_HZ = 25.0
N = int(60 * FS_HZ)
AMPLITUDE = np.array([0.02, 0.015, 0.01, 1.5, 0.8, 0.6])  # m, deg
#: Where each run starts in the motion, s (whole frames): run r at its time t shows motion(t - SHIFT_S[r]).
SHIFT_S = (0.0, 0.8, -0.48)
OFFSET = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                   [0.004, -0.002, 0.003, 0.05, -0.03, 0.02],
                   [-0.001, 0.003, -0.002, -0.04, 0.02, 0.06]])
NOISE = np.array([0.0003, 0.0003, 0.0002, 0.01, 0.01, 0.01])


def _motion(t_s: np.ndarray) -> np.ndarray:
    return np.stack([broadband(t_s, seed=k) for k in range(6)], axis=1) * AMPLITUDE


def _runs() -> tuple[np.ndarray, list[np.ndarray]]:
    rng = np.random.default_rng(7)
    t = np.arange(N) / FS_HZ
    runs = [_motion(t - shift) + OFFSET[r] + rng.normal(0.0, 1.0, (N, 6)) * NOISE
            for r, shift in enumerate(SHIFT_S)]
    return t, runs


def _expected_rmse(runs: list[np.ndarray], i: int, j: int) -> np.ndarray:
    """RMSE per DOF of run j against run i on run i's frames: frame k of i is frame k + d of j."""
    d = round((SHIFT_S[j] - SHIFT_S[i]) * FS_HZ)
    k = np.arange(N)
    k = k[(k + d >= 0) & (k + d < N)]
    return np.sqrt(np.mean((runs[j][k + d] - runs[i][k]) ** 2, axis=0))


def test_repeatability_table_matches_the_known_offsets_and_noise(page, ui_server: UiServer) -> None:
    t, runs = _runs()
    ids = [store_recording(ui_server, t, run, f"repeat run {r + 1}") for r, run in enumerate(runs)]
    pairs = [(0, 1), (0, 2), (1, 2)]
    per_pair = np.array([_expected_rmse(runs, i, j) for i, j in pairs])
    resolution, spread = per_pair.mean(axis=0), per_pair.std(axis=0)

    page.goto(f"{ui_server.url}/#/analysis")
    page.click("nav.tabs >> text=Repeatability")
    for source_id in ids:
        page.check(f"#rep-source-{source_id}")
    page.click("#rep-form button[type=submit]")
    table = page.locator("#rep-table tbody tr")
    expect(table).to_have_count(6)
    for k, dof in enumerate(DOFS):
        cells = page.locator("#rep-table tbody tr", has_text=f"{dof} (").locator("td").all_inner_texts()
        assert cells[0] == f"{dof} ({'m' if k < 3 else 'deg'})"
        shown_resolution, shown_spread, shown_noise = (float(c) for c in cells[1:4])
        assert math.isclose(shown_resolution, resolution[k], rel_tol=0.01), (dof, shown_resolution, resolution[k])
        assert math.isclose(shown_spread, spread[k], rel_tol=0.03, abs_tol=2e-3 * resolution[k]), (dof, shown_spread, spread[k])
        assert math.isclose(shown_noise, resolution[k] / math.sqrt(2), rel_tol=0.01)
    # The pairs: the lag found is the difference of the runs' known starts.
    rows = page.locator("#rep-pairs tbody tr")
    expect(rows).to_have_count(3)
    for n, (i, j) in enumerate(pairs):
        cells = rows.nth(n).locator("td").all_inner_texts()
        assert f"source {ids[i]}" in cells[0] and f"source {ids[j]}" in cells[1]
        assert abs(float(cells[2]) - (SHIFT_S[i] - SHIFT_S[j])) < 0.01
        for k in range(6):
            assert math.isclose(float(cells[4 + k]), per_pair[n, k], rel_tol=0.01)
    page.wait_for_selector("#rep-figure-0 .main-svg")
    # Three runs overlaid in each of the six DOF panels.
    assert page.evaluate("document.querySelector('#rep-figure-0').data.length") == 18
    shot(page, "page-analysis-repeatability")
    assert page.vm_errors == []


def _write_motions(path: Path, t: np.ndarray, heave_m: np.ndarray) -> Path:
    lines = ["t,frame,surge,sway,heave,roll,pitch,yaw,rms_px,n_points,status"]
    lines += [f"{ti:.4f},{i},0.0,0.0,{h:.6f},0.0,0.0,0.0,0.08,14,ok" for i, (ti, h) in enumerate(zip(t, heave_m))]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_repeatability_of_uploaded_files_and_too_few_runs(page, ui_server: UiServer, tmp_path: Path) -> None:
    t = np.arange(N) / FS_HZ
    heave = 0.02 * broadband(t, seed=3)
    offset_m = 0.0025  # the second run 2.5 mm higher throughout: RMSE = 2.5 mm exactly
    first = _write_motions(tmp_path / "run_a.csv", t, heave)
    second = _write_motions(tmp_path / "run_b.csv", t, heave + offset_m)
    page.goto(f"{ui_server.url}/#/analysis/repeatability")
    page.set_input_files("#rep-files", [str(first)])
    page.click("#rep-form button[type=submit]")
    expect(page.locator("#rep-result .error")).to_contain_text("at least two runs")
    page.set_input_files("#rep-files", [str(first), str(second)])
    for dof in DOFS:
        if dof != "heave":
            page.uncheck(f"#rep-dof-{dof}")
    page.click("#rep-form button[type=submit]")
    expect(page.locator("#rep-table tbody tr")).to_have_count(1)
    cells = page.locator("#rep-table tbody tr").locator("td").all_inner_texts()
    assert cells[0] == "heave (m)"
    assert math.isclose(float(cells[1]), offset_m, rel_tol=0.002)
    pair = page.locator("#rep-pairs tbody tr").locator("td").all_inner_texts()
    assert pair[0] == "run_a.csv" and pair[1] == "run_b.csv"
    assert abs(float(pair[2])) < 0.005
    assert page.vm_errors == []
