"""The live page's under-keel clearance panel (frontend/js/ukc_panel.js) in a real browser.

The truth is a hand calculation (analysis/ukc.py's model, a box barge, bilge radius 0):
a stored recording of a berth holds the vessel at heave -0.03 m and pitch +0.5 deg (bow
down). The lowest keel point is then the forward corner, L/2 ahead of the centre of
gravity and KG below it: it is lowered by the heave and by (L/2) sin(pitch), and raised by
KG (1 - cos(pitch)) as it swings about the CoG, so::

    sinkage = 0.03 + 100 sin(0.5 deg) - 8 (1 - cos(0.5 deg))   = 0.90235 m
    UKC     = depth 12.0 + tide 0.5 - draft 10.0 - sinkage      = 1.59765 m

With a threshold of 1.4 m the panel must say OK; with 1.8 m, BELOW THRESHOLD (it polls
the berth's UKC every 5 s, so the second state appears without reloading the page).
"""

from __future__ import annotations

import math

import numpy as np
from playwright.sync_api import expect

from conftest import UiServer, shot
from ui_store import new_berth, store_recording

HEAVE_M, PITCH_DEG = -0.03, 0.5
DEPTH_M, TIDE_M, DRAFT_M, LENGTH_M, BEAM_M, KG_M = 12.0, 0.5, 10.0, 200.0, 32.0, 8.0
_POLL_WAIT_MS = 30000  # a few of the panel's 5 s polls on a busy machine


def _expected_ukc_m() -> float:
    pitch = math.radians(PITCH_DEG)
    sinkage = -HEAVE_M + LENGTH_M / 2 * math.sin(pitch) - KG_M * (1 - math.cos(pitch))
    return DEPTH_M + TIDE_M - DRAFT_M - sinkage


def _put_settings(ui_server: UiServer, berth: int, threshold_m: float) -> None:
    body = {"depth_to_chart_datum_m": DEPTH_M, "static_draft_m": DRAFT_M, "length_m": LENGTH_M,
            "beam_m": BEAM_M, "kg_m": KG_M, "tide_m": TIDE_M, "threshold_m": threshold_m}
    answer = ui_server.api(f"/api/v1/berths/{berth}/ukc/settings", method="PUT", json=body)
    assert answer.status_code == 200, answer.text


def test_ukc_panel_says_ok_above_and_below_threshold_under_it(page, ui_server: UiServer) -> None:
    expected = _expected_ukc_m()
    assert abs(expected - 1.59765) < 1e-4  # the docstring's arithmetic
    berth = new_berth(ui_server, "UKC quay")
    t = np.arange(0.0, 20.0, 1 / 25.0)
    motions = np.zeros((t.size, 6))
    motions[:, 2], motions[:, 4] = HEAVE_M, PITCH_DEG
    store_recording(ui_server, t, motions, "moored, bow down", berth_id=berth)

    _put_settings(ui_server, berth, threshold_m=expected - 0.2)
    page.goto(f"{ui_server.url}/#/berths/{berth}/live")
    state = page.locator("#live-ukc-state")
    expect(state).to_have_text("OK", timeout=_POLL_WAIT_MS)
    expect(state).to_have_attribute("data-ukc-state", "ok")
    expect(state).to_have_class("status s-normal")
    expect(page.locator("#live-ukc-value")).to_have_text(f"{expected:.2f} m")
    expect(page.locator("#live-ukc")).to_contain_text("fwd")  # the bow corners are the lowest
    # The alarm is judged on live streams only: a stored recording leaves it at no data.
    expect(page.locator("#live-ukc-alarm")).to_have_attribute("data-alarm-state", "no_data")

    _put_settings(ui_server, berth, threshold_m=expected + 0.2)
    expect(state).to_have_text("BELOW THRESHOLD", timeout=_POLL_WAIT_MS)
    expect(state).to_have_attribute("data-ukc-state", "below")
    expect(state).to_have_class("status s-alarm")
    expect(page.locator("#live-ukc-value")).to_have_text(f"{expected:.2f} m")
    expect(page.locator("#live-ukc")).to_contain_text(f"{expected + 0.2:.2f} m")  # the threshold shown
    shot(page, "live-ukc-below")
    assert page.vm_errors == []
