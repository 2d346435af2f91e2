"""A real RTSP server on loopback for the live-stream tests and the latency benchmark.

GStreamer's RTSP server (Debian's ``gir1.2-gst-rtsp-server-1.0`` and plugins) runs in its
own process with the **system** ``/usr/bin/python3`` (the GI bindings are not in the
virtualenv). It serves a synthetic clip in an endless loop at its frame rate: the clip's
H.264 access units (no B-frames, an IDR every second, parameter sets in-band) are pushed
through ``appsrc`` with continuous timestamps, so the stream looks like a camera's. The
clip is rendered with a motion whose periods divide its length, so the loop has no seam
and its ground truth holds for every pass.

Each new client gets the loop from ``first_frame`` (an IDR when it is a multiple of 25).
The server can be killed (SIGKILL), stopped (SIGSTOP, a hung camera), continued and
restarted on the same port; it binds 127.0.0.1 only and is always killed at the end.
(One slice per frame: multi-slice frames sent through ``rtph264pay`` came out of FFmpeg,
the CLI too, with all but the last slice damaged.)
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import time
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

SYSTEM_PYTHON = "/usr/bin/python3"
LOOP_FPS = 25

_SERVER = r'''
import struct, sys
import gi
gi.require_version("Gst", "1.0"); gi.require_version("GstRtspServer", "1.0")
from gi.repository import Gst, GstRtspServer, GLib
Gst.init(None)
path, port, fps, user, password, first = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5], int(sys.argv[6])
units = []
with open(path, "rb") as f:
    while len(head := f.read(4)) == 4:
        units.append(f.read(struct.unpack(">I", head)[0]))
period = Gst.SECOND // fps

class Loop(GstRtspServer.RTSPMediaFactory):
    def do_create_element(self, url):
        caps = f"video/x-h264,stream-format=byte-stream,alignment=au,framerate={fps}/1"
        return Gst.parse_launch(f'appsrc name=src is-live=false format=time caps="{caps}" '
                                '! h264parse ! rtph264pay name=pay0 pt=96 config-interval=-1')

    def do_configure(self, media):
        count = [0]
        def need_data(src, _length):
            k = count[0]; count[0] += 1
            buf = Gst.Buffer.new_wrapped(units[(first + k) % len(units)])
            buf.pts = buf.dts = k * period; buf.duration = period
            src.emit("push-buffer", buf)
        media.get_element().get_child_by_name("src").connect("need-data", need_data)

server = GstRtspServer.RTSPServer()
server.set_address("127.0.0.1"); server.set_service(port)
factory = Loop(); factory.set_shared(False)
if user:
    auth = GstRtspServer.RTSPAuth()
    token = GstRtspServer.RTSPToken(); token.set_string("media.factory.role", "viewer")
    auth.add_basic(GstRtspServer.RTSPAuth.make_basic(user, password), token)
    server.set_auth(auth)
    factory.add_role_from_structure(Gst.Structure.from_string(
        "viewer, media.factory.access=(boolean)true, media.factory.construct=(boolean)true")[0])
server.get_mount_points().add_factory("/clip", factory)
if server.attach(None) == 0:
    sys.exit("cannot listen on port " + port)
print("ready", flush=True)
GLib.MainLoop().run()
'''

_PROBE = ('import gi; gi.require_version("Gst", "1.0"); gi.require_version("GstRtspServer", "1.0"); '
          'from gi.repository import Gst, GstRtspServer; Gst.init(None); '
          'assert all(Gst.ElementFactory.find(e) for e in ("appsrc", "h264parse", "rtph264pay"))')


@functools.cache
def gstreamer_problem() -> str | None:
    """Why the GStreamer RTSP server cannot run here, or None when it can."""
    if not Path(SYSTEM_PYTHON).exists():
        return f"{SYSTEM_PYTHON} not found (the GStreamer server runs with the system Python)"
    done = subprocess.run([SYSTEM_PYTHON, "-c", _PROBE], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        return ("GStreamer's RTSP server is not installed (apt-get install gir1.2-gst-rtsp-server-1.0 "
                "gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-plugins-bad "
                f"python3-gst-1.0): {done.stderr.strip().splitlines()[-1:]}")
    return None


def require_gstreamer() -> None:
    """Skip the test when the server cannot run here (fail instead under VM_REQUIRE_SERVICES=1,
    as the suite does for PostgreSQL and Redis)."""
    import pytest

    problem = gstreamer_problem()
    if problem and os.environ.get("VM_REQUIRE_SERVICES", "") == "1":
        pytest.fail(f"{problem} (VM_REQUIRE_SERVICES=1)")
    if problem:
        pytest.skip(problem)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class RtspServer:
    """The loop server on ``127.0.0.1:port/clip`` (a process; see the module docstring)."""

    def __init__(self, units_path: Path, port: int | None = None, username: str = "",
                 password: str = "", first_frame: int = 0) -> None:
        self.units_path, self.port = Path(units_path), port or free_port()
        self.username, self.password, self.first_frame = username, password, first_frame
        self.process: subprocess.Popen[str] | None = None

    @property
    def url(self) -> str:
        """The stream URL, without credentials."""
        return f"rtsp://127.0.0.1:{self.port}/clip"

    def start(self, timeout_s: float = 20.0) -> RtspServer:
        """Start the server and wait until it listens."""
        args = [SYSTEM_PYTHON, "-c", _SERVER, str(self.units_path), str(self.port), str(LOOP_FPS),
                self.username, self.password, str(self.first_frame)]
        self.process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"the RTSP server exited: {self.process.stderr.read()[-2000:]}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.5):
                    return self
            except OSError:
                time.sleep(0.05)
        self.kill()
        raise RuntimeError(f"the RTSP server did not listen on port {self.port} within {timeout_s} s")

    def kill(self) -> None:
        """SIGKILL (a crashed camera); idempotent. A stopped process is continued first."""
        if self.process is not None and self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGCONT)
            self.process.kill()
            self.process.wait(10)

    def pause(self) -> None:
        """SIGSTOP: connections stay open and nothing is sent (a hung camera)."""
        assert self.process is not None
        os.kill(self.process.pid, signal.SIGSTOP)

    def resume(self) -> None:
        """SIGCONT after :meth:`pause`."""
        assert self.process is not None
        os.kill(self.process.pid, signal.SIGCONT)

    def restart(self) -> RtspServer:
        """Kill and start again on the same port."""
        self.kill()
        return self.start()

    def __enter__(self) -> RtspServer:
        return self.start() if self.process is None else self

    def __exit__(self, *exc: object) -> None:
        self.kill()


def write_access_units(video: Path, out: Path, gop: int = LOOP_FPS) -> int:
    """Re-encode ``video`` as the server's access units (4-byte length + Annex B unit each).

    No B-frames (presentation order = decoding order), an IDR every ``gop`` frames and the
    parameter sets with every IDR, as a camera sends them. Returns the number of frames.
    """
    import av

    n = 0
    with av.open(str(video)) as src, out.open("wb") as dst:
        stream = src.streams.video[0]
        enc = av.CodecContext.create("libx264", "w")
        enc.width, enc.height, enc.pix_fmt = stream.codec_context.width, stream.codec_context.height, "yuv420p"
        enc.time_base, enc.framerate = Fraction(1, LOOP_FPS), Fraction(LOOP_FPS)
        enc.gop_size, enc.max_b_frames = gop, 0
        enc.options = {"preset": "veryfast", "tune": "zerolatency", "crf": "20",
                       "x264-params": f"keyint={gop}:min-keyint={gop}:scenecut=0:bframes=0:repeat-headers=1:sliced-threads=0"}
        for frame in src.decode(stream):
            frame.pts, n = n, n + 1
            for packet in enc.encode(frame):
                dst.write(struct.pack(">I", packet.size) + bytes(packet))
        for packet in enc.encode(None):
            dst.write(struct.pack(">I", packet.size) + bytes(packet))
    return n


@dataclass(frozen=True)
class LoopClip:
    """A seamless synthetic clip: ``folder`` as written by ``render_clip`` plus ``clip.units``."""

    folder: Path
    n_frames: int

    @property
    def units(self) -> Path:
        return self.folder / "clip.units"

    def file(self, name: str) -> Path:
        return self.folder / name


def loop_motion(duration_s: float, seed: int = 7):
    """Six motions whose periods (``duration_s`` and half of it) make the loop seamless."""
    from vesselmotion.synth.motions import SineMotion

    rng = np.random.default_rng(seed)
    amplitudes = np.array([[0.015, 0.005], [0.010, 0.004], [0.006, 0.002],
                           [1.2, 0.4], [0.8, 0.3], [0.6, 0.2]])  # m and deg
    periods = np.array([[duration_s, duration_s / 2]] * 6)
    return SineMotion(amplitudes, periods, rng.uniform(0, 2 * np.pi, (6, 2)))


_CLIPS: dict[tuple, LoopClip] = {}


def loop_clip(folder: Path, size_wh: tuple[int, int] = (960, 540), duration_s: float = 4.0) -> LoopClip:
    """Render the study-like scene as a seamless loop into ``folder`` (once per process and
    size; a folder holding the same loop already, as a benchmark's cache, is reused)."""
    from vesselmotion.synth.presets import default_scene
    from vesselmotion.synth.render import RenderOptions
    from vesselmotion.synth.writer import render_clip

    key = (tuple(size_wh), duration_s)
    folder = Path(folder)
    made = {"size_wh": list(size_wh), "duration_s": duration_s, "fps": LOOP_FPS}
    stamp = folder / "loop.json"
    if key not in _CLIPS and stamp.exists() and json.loads(stamp.read_text())["made"] == made:
        _CLIPS[key] = LoopClip(folder, json.loads(stamp.read_text())["n_frames"])  # a kept cache
    if key not in _CLIPS:
        if folder.exists():
            shutil.rmtree(folder)
        render_clip(default_scene(size_wh), folder, duration_s=duration_s, fps=float(LOOP_FPS),
                    motion=loop_motion(duration_s), options=RenderOptions(seed=3))
        n = write_access_units(folder / "video.mp4", folder / "clip.units")
        stamp.write_text(json.dumps({"made": made, "n_frames": n}))  # written last: complete
        _CLIPS[key] = LoopClip(folder, n)
    return _CLIPS[key]


def truth_offset(truth_motions: np.ndarray, measured: np.ndarray,
                 rereference: bool = True) -> tuple[int, float, float]:
    """Which loop frame a measured run started at, and how well the truth then fits.

    ``measured`` (M, 6) are consecutive frames' motions (NaN rows where not measured); the
    truth (N, 6) is relative to loop frame 0. For every start k the truth of loop frames
    k, k+1, ... is compared, re-referenced to frame k when ``rereference`` (the run's zero
    is its own first frame) or as it is (the run's zero is loop frame 0). The best k has the
    smallest RMS translation error (the worst single frame is too noisy a judge on the
    twice-compressed stream: one frame's shift of the loop moves it by about as much).
    Returns ``(k, worst translation error m, worst rotation error deg)`` of the best k.
    """
    from vesselmotion.motion.poses import motions_from_poses
    from vesselmotion.synth.motions import T_earth_from_vessel

    T = T_earth_from_vessel(truth_motions)
    n, m = len(T), len(measured)
    best, best_rms = (0, np.inf, np.inf), np.inf
    for k in range(n):
        seq = T[(k + np.arange(m)) % n]
        expected = motions_from_poses(seq, seq[0]) if rereference else truth_motions[(k + np.arange(m)) % n]
        err = np.abs(expected - measured)
        rms = float(np.sqrt(np.nanmean(err[:, :3] ** 2)))
        if rms < best_rms:
            best, best_rms = (k, float(np.nanmax(err[:, :3])), float(np.nanmax(err[:, 3:]))), rms
    return best
