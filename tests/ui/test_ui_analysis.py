"""The Analysis page in a real browser (see conftest.py): a comparison with a known lag.

The truth is built here: a heave record at 25 Hz and a reference made from the same
signal with its clock 0.4 s behind (in mm), so the page must show a lag of +0.4 s
(docs/formats-analysis.md: the lag is what is added to the reference's times).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from conftest import UiServer, shot

FS_HZ = 25.0
LAG_S = 0.4
DURATION_S = 120.0


def _heave_m(t_s: np.ndarray) -> np.ndarray:
    # Incommensurate periods: a single sine would make the lag ambiguous by a period.
    return 0.02 * np.sin(2 * np.pi * t_s / 7.3) + 0.012 * np.sin(2 * np.pi * t_s / 3.1 + 0.7) \
        + 0.006 * np.sin(2 * np.pi * t_s / 13.7 + 1.9)


def _write_files(folder: Path) -> tuple[Path, Path]:
    t = np.arange(0.0, DURATION_S, 1 / FS_HZ)
    motions = folder / "run_motions.csv"
    lines = ["t,frame,surge,sway,heave,roll,pitch,yaw,rms_px,n_points,status"]
    lines += [f"{ti:.4f},{i},0.0,0.0,{_heave_m(ti):.6f},0.0,0.0,0.0,0.08,14,ok" for i, ti in enumerate(t)]
    motions.write_text("\n".join(lines) + "\n")
    # Reference clock tau = t - LAG_S: the reference's sample at tau is the motion at tau + LAG_S.
    reference = folder / "run_reference.csv"
    tau = np.arange(0.0, DURATION_S - 1.0, 1 / FS_HZ)
    rows = ["time,heave"] + [f"{x:.4f},{_heave_m(x + LAG_S) * 1000:.4f}" for x in tau]
    reference.write_text("\n".join(rows) + "\n")
    return motions, reference


def test_comparison_shows_the_known_lag_and_the_table(page, ui_server: UiServer, tmp_path: Path) -> None:
    motions, reference = _write_files(tmp_path)
    page.goto(f"{ui_server.url}/#/analysis")
    page.click("nav >> text=Analysis")  # the navigation links to it
    page.set_input_files("#analysis-motions", str(motions))
    page.set_input_files("#analysis-reference", str(reference))
    page.select_option("#analysis-length-unit", "mm")
    page.click("#analysis-form button[type=submit]")
    page.wait_for_selector("#analysis-lag")
    lag_s = float(re.match(r"\s*(-?[0-9.]+) s", page.inner_text("#analysis-lag")).group(1))
    assert abs(lag_s - LAG_S) < 0.01
    heave = page.locator("#analysis-table tbody tr", has_text="heave")
    cells = heave.locator("td").all_inner_texts()
    assert cells[0] == "heave (m)"
    rmse_m, correlation, gain = float(cells[2]), float(cells[5]), float(cells[6])
    assert rmse_m < 0.001  # same signal, mm -> m: only interpolation error remains
    assert correlation > 0.999
    assert abs(gain - 1.0) < 0.01
    page.wait_for_selector("#analysis-figure-0 .main-svg")
    shot(page, "page-analysis")
    assert page.vm_errors == []


def test_a_bad_reference_is_reported_in_words(page, ui_server: UiServer, tmp_path: Path) -> None:
    motions, _ = _write_files(tmp_path)
    bad = tmp_path / "bad_reference.csv"
    bad.write_text("time,heave\n0.0,1.0\n0.04,not-a-number\n")
    page.goto(f"{ui_server.url}/#/analysis")
    page.set_input_files("#analysis-motions", str(motions))
    page.set_input_files("#analysis-reference", str(bad))
    page.click("#analysis-form button[type=submit]")
    message = page.locator("#analysis-result .error").inner_text()
    assert "bad_reference.csv" in message
    shot(page, "analysis-error")
    # Chromium logs the 422 answer itself as a console error; nothing else may appear.
    assert [e for e in page.vm_errors if "status of 422" not in e] == []
