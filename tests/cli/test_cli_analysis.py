"""``vesselmotion compare | repeatability | verification-report | stats | ukc`` on small files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from analysis_support import broadband, motions_of
from click.testing import CliRunner

from vesselmotion.cli import main
from vesselmotion.formats.motions import write_motions

T = np.arange(0, 120, 0.04)


def _run(args: list[str]):
    return CliRunner().invoke(main, args, catch_exceptions=False)


@pytest.fixture
def files(tmp_path: Path) -> Path:
    """motions.csv (heave, roll), a reference 0.4 s late in mm and rad with sway reversed, a noisy repeat."""
    heave, roll, sway = 0.01 * broadband(T), 1.5 * broadband(T, 1), 0.02 * broadband(T, 2)
    write_motions(tmp_path / "motions.csv", motions_of(T, {"heave": heave, "roll": roll, "sway": sway}))
    rng = np.random.default_rng(3)
    write_motions(tmp_path / "repeat.csv", motions_of(T, {"heave": heave + 1e-3 * rng.standard_normal(T.size),
                                                          "roll": roll, "sway": sway}))
    tau = np.arange(2.0, 115.0, 0.01)
    on_meas = tau + 0.4  # the reference's clock runs 0.4 s behind ours
    cols = (1000 * 0.01 * broadband(on_meas) / 1.02, np.radians(1.5 * broadband(on_meas, 1)),
            -1000 * 0.02 * broadband(on_meas, 2))  # mm, rad, mm with sway reversed
    rows = [f"{t:.2f},{h:.6f},{r:.9f},{w:.6f}" for t, h, r, w in zip(tau, *cols)]
    (tmp_path / "ref.csv").write_text("# length_unit: mm\n# angle_unit: rad\ntime,heave,roll,sway\n" + "\n".join(rows) + "\n")
    # A static test: 0.5-10 s at rest, 10-20 s displaced by 12 mm in heave.
    t = np.arange(0, 20, 0.04)
    write_motions(tmp_path / "static.csv", motions_of(t, {"heave": np.where(t < 10, 0.0, 0.0121)}))
    (tmp_path / "pairs.csv").write_text("# length_unit: mm\n# scale: 100\nmotions,start_s,end_s,heave\n"
                                        "static.csv,11,19.5,12\n")
    return tmp_path


def test_compare_recovers_lag_and_gain(files: Path) -> None:
    out = files / "cmp.json"
    res = _run(["compare", str(files / "motions.csv"), str(files / "ref.csv"), "--signs", "sway=-1",
                "--no-drift", "--json", str(out), "--html", str(files / "cmp.html")])
    assert res.exit_code == 0, res.output
    assert "lag +0.400" in res.output
    body = json.loads(out.read_text())
    assert body["clock"]["lag_s"] == pytest.approx(0.4, abs=0.002)
    assert body["dofs"]["heave"]["gain"] == pytest.approx(1.02, rel=0.01)
    assert body["dofs"]["roll"]["gain"] == pytest.approx(1.0, rel=0.01)
    assert body["dofs"]["sway"]["correlation"] > 0.999  # the declared sign made it positive
    page = (files / "cmp.html").read_text()
    assert "measured vs reference" in page and "Plotly.newPlot" in page


def test_compare_bad_reference_is_one_line(files: Path) -> None:
    bad = files / "bad.csv"
    bad.write_text("t,heave\n0,1\n0.1,x\n")
    res = CliRunner().invoke(main, ["compare", str(files / "motions.csv"), str(bad)])
    assert res.exit_code == 2
    assert res.output.strip().splitlines() == [f"error: {bad}: line 3 column heave: a number or empty, got 'x'"]


def test_repeatability_table(files: Path) -> None:
    out = files / "rep.json"
    res = _run(["repeatability", str(files / "motions.csv"), str(files / "repeat.csv"), "--dofs", "heave,roll",
                "--json", str(out)])
    assert res.exit_code == 0, res.output
    body = json.loads(out.read_text())
    assert body["resolution"]["heave"] == pytest.approx(1e-3, rel=0.05)  # one run has the noise: RMSE = sigma
    # Roll is the same in both runs; what is left is the lag's uncertainty (~1 ms here, from
    # the heave noise) times roll's rate: well under 1 % of its 1.5 deg scale.
    assert body["resolution"]["roll"] < 0.005
    assert body["runs"] == ["motions.csv", "repeat.csv"]


def test_verification_report(files: Path) -> None:
    out = files / "ver.json"
    res = _run(["verification-report", str(files / "pairs.csv"), "--json", str(out), "--html", str(files / "v.html")])
    assert res.exit_code == 0, res.output
    row = json.loads(out.read_text())["rows"][0]
    # 12.1 mm measured for 12 mm: 0.833 %; at 1:100 a 0.01 m error, within 0.1 m.
    assert row["error_percent"] == pytest.approx(100 * 0.1 / 12)
    assert row["error_prototype"] == pytest.approx(0.01) and row["meets_criterion"] is True
    assert "0.833" in res.output and "yes" in res.output


def test_stats_and_ukc(files: Path) -> None:
    res = _run(["stats", str(files / "motions.csv"), "--json", str(files / "s.json")])
    assert res.exit_code == 0, res.output
    heave = json.loads((files / "s.json").read_text())["dofs"]["heave"]
    assert heave["significant_amplitude"] == pytest.approx(2 * np.std(0.01 * broadband(T)), rel=1e-6)
    tide = files / "tide.csv"
    tide.write_text("t,level\n0,1.0\n200,2.0\n")
    res = _run(["ukc", str(files / "motions.csv"), "--depth", "0.3", "--draft", "0.12", "--length", "2.6",
                "--beam", "0.4", "--tide", str(tide), "--threshold", "1.15", "--json", str(files / "u.json"),
                "--out", str(files / "u.csv")])
    assert res.exit_code == 0, res.output
    u = json.loads((files / "u.json").read_text())
    assert u["n"] == T.size and u["min_ukc_m"] < 0.3 + 1.0 - 0.12
    lines = (files / "u.csv").read_text().splitlines()
    assert lines[0] == "t,ukc,sinkage,tide,corner" and len(lines) == T.size + 1
    res = CliRunner().invoke(main, ["ukc", str(files / "motions.csv"), "--depth", "1", "--draft", "0.1", "--length",
                                    "2", "--beam", "0.3", "--tide", "nonsense"])
    assert res.exit_code == 2 and "neither a number" in res.output
