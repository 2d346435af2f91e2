"""Live frame sources: URLs and credentials, an HTTP MJPEG camera, an RTSP camera (real servers)."""

from __future__ import annotations

import base64
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np
import pytest
from rtsp_server import RtspServer, free_port, loop_clip, require_gstreamer

from vesselmotion.errors import VideoOpenError
from vesselmotion.ingest.stream import (Credentials, LiveStream, StreamLost, StreamOptions,
                                        check_stream_url, redact, split_credentials,
                                        url_with_credentials)

PASSWORD = "p@ss:w/rd %"
QUICK = StreamOptions(open_timeout_s=3.0, read_timeout_s=2.0)


@pytest.mark.parametrize("text, expected", [
    ("", ""),
    ("no url here", "no url here"),
    ("rtsp://cam.example/live", "rtsp://cam.example/live"),
    ("cannot open 'rtsp://op:secret@10.0.0.1:554/s1' (401)", "cannot open 'rtsp://***@10.0.0.1:554/s1' (401)"),
    ("http://op@cam/mjpg and rtsps://a:b@c/d", "http://***@cam/mjpg and rtsps://***@c/d"),
])
def test_redact_removes_the_user_info_of_every_url(text, expected):
    assert redact(text) == expected


def test_redact_removes_given_secrets_raw_and_percent_encoded():
    out = redact(f"password {PASSWORD} or p%40ss%3Aw%2Frd%20%25", (PASSWORD,))
    assert PASSWORD not in out and "p%40ss" not in out and out.count("***") == 2


def test_credentials_round_trip_through_a_url_and_never_show():
    creds = Credentials("op", PASSWORD)
    url = url_with_credentials("rtsp://10.0.0.1:554/s1", creds)
    assert url == "rtsp://op:p%40ss%3Aw%2Frd%20%25@10.0.0.1:554/s1"
    bare, back = split_credentials(url)
    assert bare == "rtsp://10.0.0.1:554/s1" and back == creds
    assert PASSWORD not in repr(back)
    assert split_credentials("http://[::1]:8080/v") == ("http://[::1]:8080/v", None)
    assert url_with_credentials("http://cam/v", None) == "http://cam/v"


@pytest.mark.parametrize("url", ["file:///etc/passwd", "rtmp://cam/live", "rtsp://", "cam:554", ""])
def test_only_live_stream_urls_are_accepted(url):
    with pytest.raises(VideoOpenError, match="not a live stream URL"):
        check_stream_url(url)


def test_a_refused_connection_fails_quickly_without_the_password():
    stream = LiveStream(f"rtsp://127.0.0.1:{free_port()}/x", Credentials("op", PASSWORD), QUICK)
    t0 = time.monotonic()
    with pytest.raises(VideoOpenError) as err:
        stream.open()
    assert time.monotonic() - t0 < 3.0
    assert "refused" in str(err.value).lower()
    assert "p%40ss" not in str(err.value) and PASSWORD not in str(err.value)


class _Mjpeg(BaseHTTPRequestHandler):
    """A multipart JPEG camera at 25 fps that wants HTTP basic authentication."""

    jpeg = b""
    n_frames = 30
    expected = "Basic " + base64.b64encode(f"op:{PASSWORD}".encode()).decode()

    def log_message(self, *_args):  # quiet
        pass

    def do_GET(self):  # noqa: N802 - http.server's name
        if self.headers.get("Authorization") != self.expected:
            self.send_response(401)
            self.send_header("WWW-Authenticate", 'Basic realm="cam"')
            self.end_headers()
            return
        self.send_response(200)
        self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
        self.end_headers()
        try:
            for _ in range(self.n_frames):
                self.wfile.write(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n"
                                 % len(self.jpeg) + self.jpeg + b"\r\n")
                self.wfile.flush()
                time.sleep(0.04)
        except OSError:
            pass


@pytest.fixture(scope="module")
def mjpeg_camera():
    image = np.full((120, 160), 60, np.uint8)
    cv2.circle(image, (80, 60), 30, 200, -1)
    _Mjpeg.jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()
    server = ThreadingHTTPServer(("127.0.0.1", 0), _Mjpeg)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/video", image
    server.shutdown()
    server.server_close()


def test_mjpeg_over_http_with_a_login_gives_frames_stamped_on_arrival(mjpeg_camera):
    url, image = mjpeg_camera
    with LiveStream(url, Credentials("op", PASSWORD), QUICK) as stream:
        info = stream.open()
        assert (info.width, info.height, info.timestamps, info.fps_nominal) == (160, 120, "arrival", 0.0)
        t0 = time.time()
        frames = []
        with pytest.raises(StreamLost, match="stream lost"):  # the camera stops after 30
            for frame in stream.frames():
                frames.append(frame)
    assert len(frames) == 30
    assert np.abs(frames[0].image.astype(int) - image).mean() < 2.0  # JPEG, full range
    times = np.array([f.captured_s for f in frames])
    assert all(f.pts_s is None and f.captured_s == f.received_s for f in frames)
    assert abs(times[0] - t0) < 1.0 and np.all(np.diff(times) > 0)
    assert np.median(np.diff(times)) == pytest.approx(0.04, abs=0.01)


def test_a_wrong_password_is_refused_and_not_repeated(mjpeg_camera):
    url, _ = mjpeg_camera
    with pytest.raises(VideoOpenError, match="401") as err:
        LiveStream(url, Credentials("op", "wrong-Secret"), QUICK).open()
    assert "wrong-Secret" not in str(err.value)


@pytest.fixture(scope="module")
def rtsp_loop(tmp_path_factory):
    require_gstreamer()
    clip = loop_clip(tmp_path_factory.getbasetemp() / "loop_clip")
    with RtspServer(clip.units) as server:
        yield server


def test_rtsp_frames_carry_camera_times_anchored_to_the_wall_clock(rtsp_loop):
    with LiveStream(rtsp_loop.url, None, QUICK) as stream:
        info = stream.open()
        assert (info.width, info.height, info.fps_nominal, info.codec, info.timestamps) == \
            (960, 540, 25.0, "h264", "pts")
        frames = []
        for frame in stream.frames():
            frames.append(frame)
            if len(frames) == 30:
                break
    captured = np.array([f.captured_s for f in frames[1:]])  # frame 0 may come without a pts
    pts = np.array([f.pts_s for f in frames[1:]])
    delay = np.array([f.received_s for f in frames[1:]]) - pts
    # The camera's spacing (40 ms). The offset captured - pts is the least arrival delay seen
    # so far: it only falls, to a less delayed frame's, so a step is at most 40 ms and shorter
    # exactly by the delay it removes (how much depends on the machine's load: not a bound
    # to test); never after arrival.
    np.testing.assert_allclose(np.diff(pts), 0.04, atol=1e-6)
    offset = captured - pts
    assert np.all(np.diff(captured) <= 0.04 + 1e-6)
    np.testing.assert_allclose(offset, np.minimum(offset[0], np.minimum.accumulate(delay)), atol=1e-6)
    assert all(f.captured_s <= f.received_s + 1e-9 for f in frames)
    assert abs(captured[-1] - time.time()) < 2.0
