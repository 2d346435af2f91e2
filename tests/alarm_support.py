"""The alarm tests' synthetic motion series, its transitions worked out by hand, a site, and
a webhook receiver on loopback that checks signatures independently of the code under test.

The berth judges heave only: peak-to-peak over 10 prototype minutes, criterion 1.0 m,
warning at 80 % (0.8 m), hysteresis 10 % (clears below 0.9 m and 0.72 m), holds 30 s up
and 60 s down, no_data after 60 s, 80 % coverage. The vessel is a **1:100 model**: lengths
x100, times /10, so on the model's clock the window is 60 s, the holds 3 s and 6 s, the
timeout 6 s. One sample a second (fps 1), t = T0 + i.

Heave alternates in sign every sample, ``x_i = +-A_i / 2`` (+ on even i), so the
peak-to-peak of a window is (largest A among its even samples + largest A among its odd
samples) / 2. Prototype amplitudes A (model: A / 100):

=========  =====  ==============================================================
i          A (m)  what the machine sees (window = samples i-59 .. i)
=========  =====  ==============================================================
0-99       0.5    first value at i = 47 (48 samples = 80 % of 60): no_data -> normal
100-199    0.9    i=100: (0.5+0.9)/2 = 0.7; from 101: 0.9 >= 0.8; held 3 s -> warning at 104
200-299    1.2    i=200: (0.9+1.2)/2 = 1.05 >= 1.0; held 3 s -> alarm at 203 (value 1.2)
300-399    0.85   sample 299 (1.2) leaves at 359: 0.85 < 0.9 from 359; 6 s -> warning at 365
400-499    0.5    i=458: (0.85+0.5)/2 = 0.675 < 0.72; 6 s -> normal at 464 (value 0.5)
500-509    lost   last measured 499; 505 - 499 = 6 s -> no_data at 505
510-599    0.5    510: 50 of 60 samples measured (83 %): value 0.5 -> normal at 510
(none)            no sample after 599: a tick at 605 -> no_data
=========  =====  ==============================================================
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import json
import math
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from vesselmotion.db.repositories import berths, cameras, sources, vessels, webhooks
from vesselmotion.db.session import session_scope
from vesselmotion.live.channel import InProcessChannel

T0 = 1_700_000_000.0
SCALE = 100.0
N_SAMPLES = 600
TICK_INDEX = 605
CRITERIA = {"overrides": {"heave": {"limit": 1.0, "statistic": "peak_to_peak"}},
            "settings": {"hold_s": 30.0, "clear_hold_s": 60.0, "hysteresis": 0.1,
                         "no_data_timeout_s": 60.0, "window_s": 600.0}}

# (sample index, from, to, value m, threshold m), from the table above.
EXPECTED = [(47, "no_data", "normal", 0.5, 0.8),
            (104, "normal", "warning", 0.9, 0.8),
            (203, "warning", "alarm", 1.2, 1.0),
            (365, "alarm", "warning", 0.85, 0.9),
            (464, "warning", "normal", 0.5, 0.72),
            (505, "normal", "no_data", None, None),
            (510, "no_data", "normal", 0.5, 0.8)]
EXPECTED_TICK = (TICK_INDEX, "normal", "no_data", None, None)


def amplitude_m(i: int) -> float:
    """Prototype amplitude A_i (NaN: not measured)."""
    for end, amplitude in ((100, 0.5), (200, 0.9), (300, 1.2), (400, 0.85), (500, 0.5),
                           (510, math.nan)):
        if i < end:
            return amplitude
    return 0.5


def rows(first: int = 0, end: int = N_SAMPLES, t0: float = T0) -> list[tuple]:
    """Sample rows (frame, t_s, surge..yaw, rms_px, n_points, status) at model scale."""
    out = []
    for i in range(first, end):
        a = amplitude_m(i)
        if math.isnan(a):
            out.append((i, t0 + i, None, None, None, None, None, None, None, 0, "lost"))
            continue
        heave = (a / 2 if i % 2 == 0 else -a / 2) / SCALE
        out.append((i, t0 + i, 0.0, 0.0, heave, 0.0, 0.0, 0.0, 0.3, 16, "ok"))
    return out


@dataclass(frozen=True)
class Site:
    berth: int
    other_berth: int
    camera: int
    vessel: int
    stream: int


def add_site(sessions) -> Site:  # noqa: ANN001
    """Two berths (the first with the criteria above), a camera, the 1:100 model vessel
    "MV Model" and a live stream source at 1 frame/s."""
    from vesselmotion.workers import alarm_store

    with session_scope(sessions) as s:
        berth = berths.create_berth(s, "Quay 1")
        other = berths.create_berth(s, "Quay 2")
        alarm_store.save_criteria(s, berth.id, None, CRITERIA["overrides"], CRITERIA["settings"])
        camera = cameras.create_camera(s, berth.id, "cam A")
        vessel = vessels.create_vessel(s, "MV Model", {"name": "MV Model"}, scale=SCALE)
        stream = sources.create_source(s, sources.SourceSpec(
            kind="stream", berth_id=berth.id, camera_id=camera.id, vessel_id=vessel.id,
            uri="rtsp://127.0.0.1:1/cam", fps=1.0))
        return Site(berth.id, other.id, camera.id, vessel.id, stream.id)


def subscribe(sessions, url: str, berth_id: int | None = None,  # noqa: ANN001
              event_types: tuple[str, ...] = (), secret: str | None = None) -> tuple[int, str]:
    """A subscription straight through the repository; (id, secret)."""
    from vesselmotion.alerts import generate_secret

    secret = secret or generate_secret()
    with session_scope(sessions) as s:
        return webhooks.create_subscription(s, url, secret, event_types, berth_id).id, secret


def allow_loopback(sessions) -> None:  # noqa: ANN001
    with session_scope(sessions) as s:
        webhooks.add_allow_entry(s, "127.0.0.1", "the tests' receiver")


# ------------------------------------------------------------------ the receiver
def expected_signature(secret: str, msg_id: str, timestamp: str, body: bytes) -> str:
    """``v1,<base64 HMAC-SHA256>`` computed here from the Standard Webhooks text, not with
    the project's signing code."""
    key = base64.b64decode(secret.removeprefix("whsec_"))
    content = f"{msg_id}.{timestamp}.".encode() + body
    return "v1," + base64.b64encode(hmac.new(key, content, hashlib.sha256).digest()).decode()


@dataclass
class Received:
    headers: dict[str, str]
    body: bytes
    verdict: str  # "ok", "bad signature", "stale", "missing headers"

    @property
    def webhook_id(self) -> str:
        return self.headers.get("webhook-id", "")

    @property
    def payload(self) -> dict[str, Any]:
        return json.loads(self.body)


@dataclass
class Receiver:
    """An HTTP receiver on 127.0.0.1 that verifies every request like a real one would.

    ``answers``: status codes to give in turn (the last repeats); ``hold``: an event the
    handler waits on before answering (a receiver that is slow to answer).
    """

    secret: str
    answers: list[int] = field(default_factory=lambda: [200])
    hold: threading.Event | None = None
    received: list[Received] = field(default_factory=list)
    tolerance_s: float = 300.0
    arrived: threading.Event = field(default_factory=threading.Event)

    def verdict(self, headers: dict[str, str], body: bytes) -> str:
        msg_id, stamp = headers.get("webhook-id"), headers.get("webhook-timestamp")
        signatures = headers.get("webhook-signature", "").split()
        if not (msg_id and stamp and signatures):
            return "missing headers"
        if abs(time.time() - int(stamp)) > self.tolerance_s:
            return "stale"
        if expected_signature(self.secret, msg_id, stamp, body) not in signatures:
            return "bad signature"
        return "ok"

    def start(self, port: int = 0) -> str:
        """Serve on 127.0.0.1:``port`` (0: any free port); the URL to subscribe."""
        receiver = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 - http.server's API
                body = self.rfile.read(int(self.headers.get("content-length", 0)))
                headers = {k.lower(): v for k, v in self.headers.items()}
                verdict = receiver.verdict(headers, body)
                receiver.received.append(Received(headers, body, verdict))
                receiver.arrived.set()
                if receiver.hold is not None:
                    receiver.hold.wait(60)
                n = len(receiver.received)
                code = 401 if verdict != "ok" else receiver.answers[min(n, len(receiver.answers)) - 1]
                self.send_response(code)
                self.send_header("content-length", "2")
                self.end_headers()
                self.wfile.write(b"ok")

            def log_message(self, *args) -> None:  # noqa: ANN002 - quiet
                pass

        self._server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self._server.daemon_threads = True
        threading.Thread(target=self._server.serve_forever, daemon=True).start()
        return f"http://127.0.0.1:{self._server.server_address[1]}/hook"

    def stop(self) -> None:
        if self.hold is not None:
            self.hold.set()
        if not hasattr(self, "_server"):
            return
        self._server.shutdown()
        self._server.server_close()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on (now)."""
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_for(condition, timeout_s: float, what: str) -> None:  # noqa: ANN001
    """Poll ``condition()`` until true; fail with ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


class CapturingChannel(InProcessChannel):
    """The in-process live channel, keeping a copy of what was published."""

    def __init__(self) -> None:
        super().__init__()
        self.published: list[tuple[int, dict]] = []

    def publish(self, berth_id, message, *, keep_t_s=None) -> None:  # noqa: ANN001
        self.published.append((berth_id, message))
        super().publish(berth_id, message, keep_t_s=keep_t_s)
