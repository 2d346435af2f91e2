"""The dashboard in a real browser against a real server and worker (see conftest.py).

The truths are independent of the dashboard: the synthetic clip's rendered point positions
(``truth_points.npz``) for the seeding clicks, the clip's frame count for the processing,
the criteria the demo set below and above the clip's own motion for the alarm.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ADMIN_EMAIL, UiServer, shot

from vesselmotion.formats.motions import read_motions

pytestmark = pytest.mark.slow

PAGES = [
    ("overview", "/", "#overview-updated"),
    ("history", "/berths/{berth}/history", "#history-plot .main-svg"),
    ("recordings", "/recordings", "#recordings-list table"),
    ("recording", "/recordings/{recording}", "#recording-plot .main-svg"),
    ("setup-berths", "/setup/berths", "#setup-berths table"),
    ("setup-cameras", "/setup/cameras", "#setup-cameras [data-camera-id]"),
    ("setup-vessels", "/setup/vessels", "#setup-vessels table"),
    ("setup-criteria", "/setup/criteria", "#crit-preset"),
    ("setup-webhooks", "/setup/webhooks", "#hook-url"),
    ("setup-users", "/setup/users", "#user-email"),
    ("seeding", "/seed", "#seed-work section"),
]


def _wait_for_demo_job(ui_server: UiServer) -> None:
    import time

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        recording = ui_server.api(f"/api/v1/sources/{ui_server.demo['recording']}").json()
        if recording.get("status") == "ready":
            return
        time.sleep(0.5)
    pytest.fail(f"the demo recording was not measured within 60 s: {recording}")


def test_every_page_renders_without_console_errors(page, ui_server: UiServer) -> None:
    _wait_for_demo_job(ui_server)
    for name, path, ready in PAGES:
        page.goto(f"{ui_server.url}/#{path.format(**ui_server.demo)}")
        page.wait_for_selector(ready)
        page.wait_for_load_state("networkidle")
        shot(page, f"page-{name}")
    assert page.inner_text("#who").startswith(ADMIN_EMAIL)
    assert page.vm_errors == []


def test_overview_shows_the_demo_berth_with_its_status(page, ui_server: UiServer) -> None:
    page.goto(f"{ui_server.url}/#/")
    card = page.locator(f"[data-berth-id='{ui_server.demo['berth']}']")
    card.locator("h2").wait_for()
    assert "Demo berth" in card.inner_text()
    assert card.locator(".badge.demo").count() == 1
    assert card.locator(".bars").count() == 1
    assert page.vm_errors == []


def test_seeding_clicks_give_the_points_where_they_are(page, ui_server: UiServer) -> None:
    truth = np.load(ui_server.clip / "truth_points.npz")
    where = {(str(t), str(p)): (xy, bool(v)) for t, p, xy, v in
             zip(truth["targets"], truth["points"], truth["xy_px"][0], truth["visible"][0])}
    page.goto(f"{ui_server.url}/#/seed?source={ui_server.demo['recording']}&frame=0")
    canvas = page.locator("#seed-canvas")
    canvas.wait_for()
    page.wait_for_function("document.querySelector('#seed-canvas').dataset.scale > 0")
    canvas.focus()
    for _ in range(2):
        page.keyboard.press("+")  # zoomed in: clicks must still land where they are meant
    shot(page, "seeding-zoomed")
    clicked = {}
    n_points = page.locator("#seed-points li").count()
    for k in range(n_points):
        prompt = page.inner_text("#seed-prompt")
        target, point = prompt.removeprefix("Click ").split(" (")[0].split(" · ")
        xy, visible = where[(target, point)]
        if not visible:
            page.click("#seed-skip")
            continue
        _click_image_point(page, canvas, xy)
        clicked[(target, point)] = xy
        if k == 1:  # one undo: the same point is asked again
            page.click("#seed-undo")
            assert f"{target} · {point}" in page.inner_text("#seed-prompt")
            _click_image_point(page, canvas, xy)
    shot(page, "seeding-done")
    seed = json.loads(page.locator("#seed-json").text_content())
    assert seed["frame"] == 0
    got = {(t, p): xy for t, pts in seed["targets"].items() for p, xy in pts.items()}
    assert set(got) == set(clicked) and len(got) >= 12
    errors = [np.hypot(*(np.array(got[k]) - clicked[k])) for k in got]
    assert max(errors) < 0.6, errors  # 0.1 px rounding + the pointer's sub-pixel position
    page.click("#seed-save")
    page.wait_for_selector("text=Saved")
    assert page.vm_errors == []


def _click_image_point(page, canvas, xy) -> None:  # noqa: ANN001
    """Click the canvas where image point ``xy`` (raw pixels) is shown, whatever the zoom."""
    view = page.evaluate("(() => { const d = document.querySelector('#seed-canvas').dataset;"
                         " return [Number(d.scale), Number(d.ox), Number(d.oy)]; })()")
    s, ox, oy = view
    box = canvas.bounding_box()
    cx, cy = (xy[0] + 0.5 - ox) * s, (xy[1] + 0.5 - oy) * s
    if not (0 <= cx < box["width"] and 0 <= cy < box["height"]):
        page.click("text=Fit")
        return _click_image_point(page, canvas, xy)
    page.mouse.click(box["x"] + cx, box["y"] + cy)


def test_upload_progress_reaches_done_and_six_plots_have_data(page, ui_server: UiServer) -> None:
    demo = ui_server.demo
    seed = json.loads((ui_server.clip / "seed.json").read_text())
    n_frames = len(read_motions(ui_server.clip / "truth.csv").t_s)
    page.goto(f"{ui_server.url}/#/recordings")
    page.wait_for_selector("#upload-form")
    page.select_option("#up-berth", str(demo["berth"]))
    page.wait_for_function(f"[...document.querySelectorAll('#up-camera option')].some(o => o.value === '{demo['camera']}')")
    page.select_option("#up-camera", str(demo["camera"]))
    page.select_option("#up-vessel", str(demo["vessel"]))
    page.set_input_files("#up-file", str(ui_server.clip / "video.mp4"))
    page.select_option("#up-seed-mode", "paste")
    page.fill("#up-seed", json.dumps(seed))
    page.fill("#up-name", "UI test upload")
    page.click("#up-submit")
    page.wait_for_selector("#upload-text >> text=Uploaded 100 %")
    page.wait_for_selector("#job-text >> text=Done", timeout=60000)
    assert page.inner_text("#job-text") == f"Done: {n_frames} of {n_frames} frames (100 %)"
    assert page.get_attribute("#job-bar", "value") == "1"
    shot(page, "upload-done")
    page.click("#job-result")
    page.wait_for_function("""(() => { const gd = document.getElementById('recording-plot');
        return gd && gd.data && gd.data.length === 6 && gd.data.every(t => t.y.length > 0); })()""")
    counts = page.evaluate("document.getElementById('recording-plot').data.map(t => t.y.filter(v => v !== null).length)")
    assert counts == [n_frames] * 6  # every frame of the clip measured, in every row
    page.wait_for_selector("#recording-frame")
    page.wait_for_selector("text=model drawn at the measured pose")
    shot(page, "recording-result")
    assert page.vm_errors == []


def _wait_for_live_alarm(ui_server: UiServer, timeout_s: float = 90.0) -> None:
    """Until the demo stream's roll alarm is stored (the failure says what the stream did)."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        events = ui_server.api("/api/v1/alarms/events", params={"berth_id": ui_server.demo["berth"],
                                                                "dof": "roll", "state": "alarm"}).json()
        if events["items"]:
            return
        time.sleep(1.0)
    health = ui_server.api(f"/api/v1/streams/{ui_server.demo['stream']}/health").json()
    state = ui_server.api(f"/api/v1/berths/{ui_server.demo['berth']}/alarms/state").json()
    pytest.fail(f"no roll alarm within {timeout_s} s; stream health {health}; state {state}")


def test_live_alarm_appears_and_is_acknowledged(page, ui_server: UiServer) -> None:
    page.goto(f"{ui_server.url}/#/berths/{ui_server.demo['berth']}/live")
    page.wait_for_function("(() => { const gd = document.getElementById('live-plot');"
                           " return gd && gd.data && gd.data[3].x.length > 25; })()", timeout=30000)
    # The demo's roll criterion is 0.8 x the clip's own roll peak-to-peak: an alarm.
    _wait_for_live_alarm(ui_server)
    alarm = page.locator("#live-events li.s-alarm", has_text="roll")
    alarm.first.wait_for(timeout=10000)  # the page asks every 3 s
    page.wait_for_selector("text=model drawn at the measured pose", timeout=20000)
    form = alarm.first.locator("form.ack-form")
    form.locator("input").fill("seen on the UI test")
    form.locator("button").click()
    page.wait_for_selector(f"#live-events li.s-alarm >> text=acknowledged by {ADMIN_EMAIL}: seen on the UI test")
    shot(page, "live-acknowledged")
    events = ui_server.api("/api/v1/alarms/events", params={"berth_id": ui_server.demo["berth"], "dof": "roll"}).json()["items"]
    assert any(e["to_state"] == "alarm" and e["ack_by"] == ADMIN_EMAIL for e in events)
    assert page.vm_errors == []


class _Receiver:
    """A webhook receiver on loopback that answers 204 and keeps what it was sent."""

    def __init__(self) -> None:
        import threading
        from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

        received = self.received = []

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *_args):  # quiet
                pass

            def do_POST(self):  # noqa: N802 - http.server's name
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                received.append((dict(self.headers), json.loads(body)))
                self.send_response(204)
                self.end_headers()

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/hook"

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def test_setup_adds_a_user_changes_a_criterion_and_tests_a_webhook(page, ui_server: UiServer) -> None:
    berth = ui_server.demo["berth"]
    page.goto(f"{ui_server.url}/#/setup/users")
    page.fill("#user-email", "ops@example.com")
    page.fill("#user-password", "bollard fender hawser")
    page.select_option("#user-role", "operator")
    page.click("text=Add user")
    page.wait_for_selector("#setup-users td >> text=ops@example.com")

    before = ui_server.api(f"/api/v1/berths/{berth}/criteria").json()["criteria"]
    page.goto(f"{ui_server.url}/#/setup/criteria?berth={berth}")
    heave = page.locator("#crit-heave")
    heave.wait_for()
    assert float(heave.input_value()) == pytest.approx(before["heave"]["limit"])
    heave.fill(f"{before['heave']['limit'] * 1.5:.4f}")
    page.click("text=Save criteria")
    page.wait_for_selector("text=criteria saved")
    after = ui_server.api(f"/api/v1/berths/{berth}/criteria").json()["criteria"]
    assert after["heave"]["limit"] == pytest.approx(before["heave"]["limit"] * 1.5, rel=1e-4)
    assert {d: c["limit"] for d, c in after.items() if d != "heave"} == \
        {d: c["limit"] for d, c in before.items() if d != "heave"}
    shot(page, "setup-criteria-saved")

    page.goto(f"{ui_server.url}/#/setup/cameras")
    camera = page.locator(f"[data-camera-id='{ui_server.demo['camera']}']")
    camera.locator("input[aria-label='calibration file']").set_input_files(str(ui_server.clip / "camera.json"))
    camera.get_by_role("button", name="Upload", exact=True).click()
    page.wait_for_selector("#calibration-report >> text=Calibration stored")
    calibrations = ui_server.api(f"/api/v1/cameras/{ui_server.demo['camera']}/calibrations").json()
    assert len(calibrations) == 2 and calibrations[-1]["active"]

    receiver = _Receiver()
    try:
        page.goto(f"{ui_server.url}/#/setup/webhooks")
        page.fill("#allow-entry", "127.0.0.1")
        page.click("#allow-add")
        page.wait_for_selector("#setup-webhooks td >> text=127.0.0.1")
        page.fill("#hook-url", receiver.url)
        page.click("text=Add webhook")
        secret = page.locator("#hook-secret")
        secret.wait_for()
        assert secret.inner_text().startswith("whsec_")
        page.click("text=Send a test")
        import time

        deadline = time.monotonic() + 45
        while not receiver.received and time.monotonic() < deadline:
            time.sleep(0.3)
        assert receiver.received, "the test webhook did not arrive within 45 s"
        headers, body = receiver.received[0]
        assert body["type"] == "webhook.test" and "webhook-signature" in {k.lower() for k in headers}
        page.click("text=Deliveries")
        page.wait_for_selector("#hook-deliveries td >> text=webhook.test")
        shot(page, "setup-webhook-tested")
    finally:
        receiver.close()
    assert page.vm_errors == []


@pytest.mark.parametrize("path", ["/", "/berths/{berth}/live"])
def test_tablet_size_needs_no_sideways_scrolling(page, ui_server: UiServer, path: str) -> None:
    page.set_viewport_size({"width": 768, "height": 1024})
    page.goto(f"{ui_server.url}/#{path.format(**ui_server.demo)}")
    page.wait_for_selector("main h1")
    page.wait_for_timeout(1500)  # charts sized, first data drawn
    overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
    name = path.strip("/").split("/")[-1] or "overview"
    shot(page, f"tablet-{name}")
    assert overflow <= 0
    assert page.vm_errors == []


def test_zooming_the_history_asks_for_finer_data(page, ui_server: UiServer) -> None:
    page.goto(f"{ui_server.url}/#/berths/{ui_server.demo['berth']}/history")
    page.wait_for_selector("#history-plot .main-svg")
    page.wait_for_function("document.querySelector('#history-plot').data[0].x.length > 0")
    t_last = page.evaluate("""(() => { const x = document.querySelector('#history-plot').data[0].x.filter(v => v !== null);
        return new Date(x[x.length - 1]).getTime(); })()""")
    # Ten seconds at 25 frames/s: about 250 samples, every one of them shown once zoomed in.
    page.evaluate(f"Plotly.relayout('history-plot', {{'xaxis.range': [new Date({t_last} - 10000), new Date({t_last})]}})")
    page.wait_for_function("/^\\d+ samples/.test(document.querySelector('#history-note').textContent) && "
                           "Number(document.querySelector('#history-note').textContent.split(' ')[0]) < 300")
    shown = page.evaluate("document.querySelector('#history-plot').data[0].x.filter(v => v !== null).length")
    assert 150 <= shown <= 251
    shot(page, "history-zoomed")
    assert page.vm_errors == []


def test_refusals_are_shown_in_words(page, browser, ui_server: UiServer, tmp_path) -> None:  # noqa: ANN001
    notes = tmp_path / "notes.mp4"
    notes.write_text("these are not frames")
    page.goto(f"{ui_server.url}/#/recordings")
    page.wait_for_selector("#upload-form")
    page.set_input_files("#up-file", str(notes))
    page.click("#up-submit")
    error = page.locator("#up-progress .error")
    error.wait_for()
    assert error.inner_text().startswith("Upload refused: notes.mp4")
    assert [e for e in page.vm_errors if "status of 415" not in e] == []  # the refusal itself

    from conftest import _new_page

    context, guest = _new_page(browser)
    try:
        guest.goto(f"{ui_server.url}/#/login")
        guest.fill("#login-email", ADMIN_EMAIL)
        guest.fill("#login-password", "not the password at all")
        guest.click("form button[type=submit]")
        refused = guest.locator("form .error")
        refused.wait_for()
        assert refused.inner_text().startswith("Not signed in: ")
        shot(guest, "login-refused")
    finally:
        context.close()


def test_setup_creates_a_berth_camera_and_vessel_and_seeds_a_video_file(page, ui_server: UiServer) -> None:
    page.goto(f"{ui_server.url}/#/setup/berths")
    page.fill("#berth-name", "Quay 9")
    page.fill("#berth-depth", "14.5")
    page.click("text=Add berth")
    page.wait_for_selector("#setup-berths td >> text=Quay 9")
    berth = next(b for b in ui_server.api("/api/v1/berths").json()["items"] if b["name"] == "Quay 9")
    assert berth["water_depth_m"] == 14.5

    page.goto(f"{ui_server.url}/#/setup/cameras")
    page.select_option("#cam-berth", str(berth["id"]))
    page.fill("#cam-name", "cam Q9")
    page.click("text=Add camera")
    page.wait_for_selector("#setup-cameras h2 >> text=cam Q9")

    page.goto(f"{ui_server.url}/#/setup/vessels")
    page.fill("#vessel-name", "Test model")
    page.fill("#vessel-scale", "50")
    page.click("text=Add vessel")
    page.wait_for_selector("#setup-vessels td >> text=cube_1 (cuboid, 8 points, edges)")
    vessel = next(v for v in ui_server.api("/api/v1/vessels").json()["items"] if v["name"] == "Test model")
    assert vessel["scale"] == 50 and vessel["document"]["targets"][0]["size"] == [0.08, 0.08, 0.08]

    page.goto(f"{ui_server.url}/#/seed")
    page.wait_for_selector("#seed-work section")
    page.select_option("select[aria-label=vessel]", str(vessel["id"]))
    page.set_input_files("input[aria-label='video file']", str(ui_server.clip / "video.mp4"))
    page.click("text=First frame of the file")
    page.wait_for_selector("#seed-prompt >> text=Click cube_1 · -x-y-z (1 of 8)")
    shot(page, "seeding-file")
    assert page.vm_errors == []
