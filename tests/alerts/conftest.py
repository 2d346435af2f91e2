"""A real webhook receiver on 127.0.0.1 (stdlib http.server in a thread).

It checks each message as the Standard Webhooks specification says, written here from
the specification with hmac/base64 alone (not with the code under test): HMAC-SHA256 keyed
with the base64-decoded secret over ``id.timestamp.body``, any of the space-separated
``v1,`` signatures, timestamp within 5 minutes. It answers 401 to a message that fails,
else the next queued status (default 204).
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest


def spec_signature_ok(secret: str, headers: dict[str, str], body: bytes) -> str | None:
    """None when the message is authentic and fresh, else why not."""
    try:
        msg_id, stamp = headers["webhook-id"], headers["webhook-timestamp"]
        signatures = headers["webhook-signature"].split(" ")
    except KeyError as err:
        return f"missing {err}"
    if abs(time.time() - int(stamp)) > 300:
        return "stale"
    key = base64.b64decode(secret.removeprefix("whsec_"))
    mac = hmac.new(key, f"{msg_id}.{stamp}.".encode() + body, hashlib.sha256).digest()
    expected = "v1," + base64.b64encode(mac).decode()
    return None if any(hmac.compare_digest(s, expected) for s in signatures) else "bad signature"


@dataclass
class Received:
    headers: dict[str, str]
    body: bytes
    problem: str | None
    status: int


class Receiver:
    """One receiver; ``statuses`` queues the answers to give to authentic messages."""

    def __init__(self, secret: str, port: int = 0) -> None:
        self.secret = secret
        self.received: list[Received] = []
        self.statuses: list[int] = []
        self.delay_s = 0.0
        self.lock = threading.Lock()
        self.server = ThreadingHTTPServer(("127.0.0.1", port), self._handler())
        self.server.daemon_threads = True
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, args=(0.05,), daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/hooks/vm?berth=7"

    def _answer(self, headers: dict[str, str], body: bytes) -> tuple[int, bytes]:
        problem = spec_signature_ok(self.secret, headers, body)
        with self.lock:
            status = 401 if problem else (self.statuses.pop(0) if self.statuses else 204)
            self.received.append(Received(headers, body, problem, status))
        return status, (problem or "ok").encode()

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        receiver = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 - http.server's name
                body = self.rfile.read(int(self.headers.get("content-length", 0)))
                headers = {k.lower(): v for k, v in self.headers.items()}
                time.sleep(receiver.delay_s)
                status, text = receiver._answer(headers, body)
                self.send_response(status)
                if 300 <= status < 400:
                    self.send_header("location", "http://169.254.169.254/latest/meta-data/")
                self.send_header("content-length", str(len(text)))
                self.end_headers()
                self.wfile.write(text)

            def log_message(self, *args: object) -> None:
                pass

        return Handler

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(5)


@pytest.fixture
def start_receiver() -> Iterator:
    """``start_receiver(secret, port=0) -> Receiver``; all are shut down afterwards."""
    started: list[Receiver] = []

    def start(secret: str, port: int = 0) -> Receiver:
        receiver = Receiver(secret, port)
        started.append(receiver)
        return receiver

    yield start
    for receiver in started:
        receiver.close()
