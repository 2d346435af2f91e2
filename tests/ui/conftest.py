"""The dashboard's browser tests: a real server and worker, Debian's Chromium driven by Playwright.

``ui_server`` (once per run) makes a temporary data dir, migrates it, creates an admin,
installs the demo (its clip rendered into the data dir, its recording queued) and starts
``vesselmotion serve --with-worker`` on a free port, exactly what ``make run`` starts, and
waits until ``/api/health`` says the database and the worker are ok. ``signed_in`` signs in
once through the login page; ``page`` is a page with that session whose console errors and
uncaught exceptions are collected in ``page.vm_errors`` (a test ends asserting it is empty).

Screenshots go to ``$VM_TEST_ARTIFACTS`` or ``tests/ui/artifacts/`` (ignored by git).
The browser is ``/usr/bin/chromium`` (``apt-get install chromium``; Playwright's own
browser download is not used): without it the tests are skipped, and fail instead under
``VM_REQUIRE_SERVICES=1``.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

CHROMIUM = "/usr/bin/chromium"
ADMIN_EMAIL = "admin@example.com"
ADMIN_PASSWORD = "tide gauge mooring line"
_STARTUP_S = 60.0


def _required() -> bool:
    return os.environ.get("VM_REQUIRE_SERVICES", "") == "1"


def _unavailable(reason: str) -> None:
    if _required():
        pytest.fail(f"{reason} (VM_REQUIRE_SERVICES=1)")
    pytest.skip(reason)


def artifacts_dir() -> Path:
    """Where screenshots go (created)."""
    folder = Path(os.environ.get("VM_TEST_ARTIFACTS") or Path(__file__).parent / "artifacts")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(data_dir: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.upper().startswith("VM_")}
    env.update(VM_DATA_DIR=str(data_dir), VM_ENVIRONMENT="embedded", PYTHONUNBUFFERED="1")
    return env


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "vesselmotion.cli", *args]


@dataclass(frozen=True)
class UiServer:
    """The running server: its URL, data dir, the demo's ids, its clip folder and an admin
    API key (for the tests' own checks, which do not go through the browser)."""

    url: str
    data_dir: Path
    demo: dict
    log: Path
    api_key: str

    @property
    def clip(self) -> Path:
        return self.data_dir / "demo" / "clip"

    def api(self, path: str, **kwargs) -> httpx.Response:
        """A request as the admin."""
        headers = {"Authorization": f"Bearer {self.api_key}"}
        return httpx.request(kwargs.pop("method", "GET"), f"{self.url}{path}", headers=headers,
                             timeout=20, **kwargs)


def _admin_api_key(url: str) -> str:
    with httpx.Client(base_url=url, timeout=20) as client:
        me = client.post("/api/v1/auth/login", json={"email": ADMIN_EMAIL, "password": ADMIN_PASSWORD})
        me.raise_for_status()
        made = client.post(f"/api/v1/users/{me.json()['id']}/api-keys", json={"name": "ui tests"},
                           headers={"X-CSRF-Token": client.cookies.get("vm_csrf", "")})
        made.raise_for_status()
        return made.json()["key"]


def _wait_healthy(url: str, process: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + _STARTUP_S
    last = "no answer"
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"the server exited ({process.returncode}):\n{log.read_text()[-3000:]}")
        try:
            body = httpx.get(f"{url}/api/health", timeout=3).json()
            if body.get("database") == "ok" and body.get("queue") == "ok":
                return
            last = json.dumps(body)
        except (httpx.HTTPError, ValueError) as err:
            last = str(err)
        time.sleep(0.3)
    pytest.fail(f"the server was not healthy within {_STARTUP_S} s (last: {last}):\n{log.read_text()[-3000:]}")


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)  # serve stops its worker, then itself
        try:
            process.wait(40)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(10)


@pytest.fixture(scope="session")
def ui_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[UiServer]:
    if not Path(CHROMIUM).exists():
        _unavailable(f"{CHROMIUM} not found: apt-get install chromium to run the dashboard tests")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        _unavailable("the playwright package is not installed (pip install -e '.[test]')")
    root = tmp_path_factory.mktemp("ui")
    data_dir = root / "data"
    env = _env(data_dir)
    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    for args, stdin in ((("db", "upgrade"), None), (("users", "create-admin", ADMIN_EMAIL, "--password-stdin"), ADMIN_PASSWORD + "\n")):
        done = subprocess.run(_cli(*args), env=env, cwd=root, input=stdin, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
    installed = subprocess.run(_cli("demo", "install", "--base-url", url), env=env, cwd=root,
                               capture_output=True, text=True, timeout=180)
    assert installed.returncode == 0, installed.stderr
    log = root / "serve.log"
    with log.open("wb") as out:
        process = subprocess.Popen(_cli("serve", "--with-worker", "--host", "127.0.0.1", "--port", str(port)),
                                   env=env, cwd=root, stdout=out, stderr=subprocess.STDOUT)
    try:
        _wait_healthy(url, process, log)
        key = _admin_api_key(url)
        yield UiServer(url, data_dir, _demo_ids(UiServer(url, data_dir, {}, log, key)), log, key)
    finally:
        _stop(process)


def _demo_ids(server: UiServer) -> dict:
    """The demo's berth, camera, vessel, recording and stream ids, as the API lists them."""
    berth = next(b for b in _items(server.api("/api/v1/berths")) if b["name"] == "Demo berth")
    sources = _items(server.api("/api/v1/sources", params={"berth_id": berth["id"]}))
    recording = next(s for s in sources if s["kind"] == "recording")
    stream = next(s for s in sources if s["kind"] == "stream")
    return {"berth": berth["id"], "camera": recording["camera_id"], "vessel": recording["vessel_id"],
            "recording": recording["id"], "stream": stream["id"]}


def _items(response: httpx.Response) -> list:
    response.raise_for_status()
    body = response.json()
    return body["items"] if isinstance(body, dict) else body


@pytest.fixture(scope="session")
def browser(ui_server: UiServer):  # noqa: ANN201 - playwright's Browser
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield browser
        browser.close()


#: A degraded /api/health (503: the worker did not answer a ping within 2 s on a busy
#: machine) is the server's answer, shown in words in the footer; Chromium logs every
#: non-2xx response as a console error, so this one is not counted.
_HEALTH_503 = re.compile(r"status of 503 .*\(http://127\.0\.0\.1:\d+/api/health\)$")
def _new_page(browser, storage_state=None):  # noqa: ANN001, ANN202
    context = browser.new_context(viewport={"width": 1366, "height": 1000}, storage_state=storage_state)
    page = context.new_page()
    errors: list[str] = []

    def console(message) -> None:  # noqa: ANN001
        text = f"console: {message.text} ({message.location.get('url', '')})"
        if message.type == "error" and not _HEALTH_503.search(text):
            errors.append(text)

    page.on("console", console)
    page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
    page.vm_errors = errors
    page.set_default_timeout(15000)
    return context, page


@pytest.fixture(scope="session")
def signed_in(browser, ui_server: UiServer) -> dict:  # noqa: ANN001
    """Sign in once through the login page; the browser state (cookies) for the tests."""
    context, page = _new_page(browser)
    page.goto(f"{ui_server.url}/#/login")
    page.fill("#login-email", ADMIN_EMAIL)
    page.fill("#login-password", ADMIN_PASSWORD)
    shot(page, "page-login")
    page.click("form button[type=submit]")
    page.wait_for_selector("#who >> text=Sign out")
    assert page.vm_errors == []
    state = context.storage_state()
    context.close()
    return state


@pytest.fixture
def page(browser, ui_server: UiServer, signed_in: dict, request: pytest.FixtureRequest):  # noqa: ANN001, ANN201
    """A page signed in as the admin; ``page.vm_errors`` collects console errors and exceptions."""
    context, page = _new_page(browser, signed_in)
    yield page
    if getattr(request.node, "vm_failed", False):
        shot(page, f"failed-{request.node.name}")
    context.close()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):  # noqa: ANN001, ANN201 - pytest's hook
    """Mark a test that failed, so that its page is photographed for the artifacts."""
    report = yield
    if report.when == "call" and report.failed:
        item.vm_failed = True
    return report


def shot(page, name: str) -> Path:  # noqa: ANN001
    """A full-page screenshot into the artifacts folder."""
    path = artifacts_dir() / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path
