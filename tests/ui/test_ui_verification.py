"""The Analysis › Static verification tab in a real browser (see conftest.py).

The truth is built here: two stored recordings of a 1:50 model held still, whose measured
displacement differs from the known one by a chosen amount:

- recording A: at rest 0-5 s, then surge 10.5 mm (known 10 mm: +0.5 mm, 5 %) with a
  0.2 mm sway (crosstalk) for 5-15 s; the test's window is 6-14 s;
- recording B: heave 47 mm (known 50 mm: -3 mm, 6 %) and roll 2.1 deg (known 2 deg:
  5 %) throughout, entered as two tests of one pose (so neither is the other's crosstalk).

At 1:50 the surge error is 0.025 m at prototype scale (within the 0.1 m criterion), the
heave error 0.15 m (not); rotations are not judged against it. The known values are
typed in mm, as the form allows.
"""

from __future__ import annotations

import math

import numpy as np
from playwright.sync_api import expect

from conftest import UiServer, shot
from ui_store import store_recording

FS_HZ = 25.0
SCALE = 50.0


def _recordings(ui_server: UiServer) -> tuple[int, int]:
    t = np.arange(0.0, 15.0, 1 / FS_HZ)
    a = np.zeros((t.size, 6))
    held = t >= 5.0
    a[held, 0] = 0.0105
    a[held, 1] = 0.0002
    b = np.zeros((t.size, 6))
    b[:, 2] = 0.047
    b[:, 3] = 2.1
    return store_recording(ui_server, t, a, "static surge"), store_recording(ui_server, t, b, "static heave+roll")


def _fill(page, n: int, source_id: int, dof: str, known: str, window=("", "")) -> None:  # noqa: ANN001
    row = page.locator("#ver-rows tr").nth(n)
    row.locator(".ver-source").select_option(str(source_id))
    row.locator(".ver-start").fill(window[0])
    row.locator(".ver-end").fill(window[1])
    row.locator(".ver-dof").select_option(dof)
    row.locator(".ver-known").fill(known)


def _cells(page, dof: str, table: str = "#ver-table") -> list[str]:  # noqa: ANN001
    """The cells of the table's one row whose DOF column is ``dof``."""
    rows = page.locator(f"{table} tbody tr")
    found = [cells for cells in (rows.nth(i).locator("td").all_inner_texts() for i in range(rows.count()))
             if any(c.startswith(f"{dof} (") for c in cells[:2])]
    assert len(found) == 1, f"one {dof} row in {table}, got {found}"
    return found[0]


def test_verification_report_shows_the_known_errors_and_the_criterion(page, ui_server: UiServer) -> None:
    a, b = _recordings(ui_server)
    page.goto(f"{ui_server.url}/#/analysis")
    page.click("nav.tabs >> text=Static verification")
    page.locator("#ver-rows tr").first.wait_for()
    page.click("#ver-add")
    page.click("#ver-add")
    page.select_option("#ver-length-unit", "mm")
    page.fill("#ver-scale", str(SCALE))
    _fill(page, 0, a, "surge", "10", ("6", "14"))
    _fill(page, 1, b, "heave", "50")
    _fill(page, 2, b, "roll", "2")
    page.click("#ver-form button[type=submit]")
    expect(page.locator("#ver-table tbody tr")).to_have_count(3)

    # (dof, known in m or deg, measured, meets the criterion at 1:50)
    truth = [("surge", 0.010, 0.0105, "yes"), ("heave", 0.050, 0.047, "no"), ("roll", 2.0, 2.1, "–")]
    for dof, known, measured, meets in truth:
        cells = _cells(page, dof)
        error = measured - known
        assert math.isclose(float(cells[2]), known, rel_tol=1e-3), (dof, cells)
        assert math.isclose(float(cells[3]), measured, rel_tol=1e-3), (dof, cells)
        assert math.isclose(float(cells[4]), error, rel_tol=1e-3), (dof, cells)
        assert math.isclose(float(cells[5]), 100 * abs(error) / abs(known), abs_tol=0.006), (dof, cells)
        factor = SCALE if dof != "roll" else 1.0
        assert math.isclose(float(cells[8]), known * factor, rel_tol=1e-3), (dof, cells)
        assert math.isclose(float(cells[9]), error * factor, rel_tol=1e-3), (dof, cells)
        assert cells[10] == meets, (dof, cells)
    # Crosstalk: recording A's sway while surge was held; none in the heave+roll pose.
    crosstalk_m, crosstalk_deg = (float(x) for x in _cells(page, "surge")[7].split("·"))
    assert math.isclose(crosstalk_m, 0.0002, rel_tol=1e-3) and crosstalk_deg == 0.0
    assert [float(x) for x in _cells(page, "heave")[7].split("·")] == [0.0, 0.0]
    assert _cells(page, "surge")[0].startswith("1: static surge")

    # Per DOF: heave 1 test, not within the criterion.
    heave = _cells(page, "heave", "#ver-summary")
    assert heave[1] == "1" and heave[-1] == "0 of 1"

    # The accuracy figure of the translations: |error| against |known| at prototype scale,
    # with the criterion line at 0.1 m.
    page.wait_for_selector("#ver-figure-0 .main-svg")
    figure = page.evaluate("""() => { const d = document.querySelector('#ver-figure-0');
        return {shapes: d.layout.shapes.map((s) => [s.y0, s.y1]), type: d.layout.yaxis.type,
                points: d.data.map((t) => [t.name, t.x, t.y])}; }""")
    assert figure["shapes"] == [[0.1, 0.1]] and figure["type"] == "log"
    points = {name: (x[0], y[0]) for name, x, y in figure["points"]}
    assert set(points) == {"surge", "heave"}
    assert np.allclose(points["surge"], (0.5, 0.025), rtol=1e-6)
    assert np.allclose(points["heave"], (2.5, 0.15), rtol=1e-6)
    assert page.locator("#ver-figures .plot").count() == 4  # translations and rotations, |error| and %
    shot(page, "page-analysis-verification")
    assert page.vm_errors == []


def test_verification_refuses_a_zero_displacement_and_an_empty_window(page, ui_server: UiServer) -> None:
    a, _ = _recordings(ui_server)
    page.goto(f"{ui_server.url}/#/analysis/verification")
    page.locator("#ver-rows tr").first.wait_for()
    _fill(page, 0, a, "surge", "0")
    page.click("#ver-form button[type=submit]")
    expect(page.locator("#ver-result .error")).to_contain_text("test 1: the known displacement must be a non-zero number")
    # A window after the recording's end: the server's reason is shown.
    _fill(page, 0, a, "surge", "0.01", ("100", "200"))
    page.click("#ver-form button[type=submit]")
    expect(page.locator("#ver-result .error")).to_contain_text("no measured frame between 100.0 and 200.0 s")
    assert [e for e in page.vm_errors if "status of 422" not in e] == []
