"""Live frame sources: RTSP (``rtsp://``, ``rtsps://``) and HTTP(S) MJPEG cameras via PyAV.

One :class:`LiveStream` is one connection: :meth:`LiveStream.open` connects (bounded by
``open_timeout_s``), :meth:`LiveStream.frames` yields greyscale frames until the camera
stops sending; a read that waits longer than ``read_timeout_s`` ends it with
:class:`StreamLost`. Reconnecting is the caller's business (see ``stream_supervisor``):
an FFmpeg client whose server dies ends *without* an error, so the end of
:meth:`LiveStream.frames` is a drop too.

Capture times (``LiveFrame.captured_s``) are wall-clock UTC, POSIX seconds:

- **RTSP**: the camera's RTP timestamps anchored to the wall clock,
  ``captured = pts_s + offset`` with ``offset = min(arrival - pts_s)`` over the last
  ``anchor_frames`` frames. The least-delayed frame fixes the offset, so network and
  decoder jitter do not enter the times, no frame is stamped after it arrived, and a
  drift between the camera's and this machine's clocks is followed within that window.
  A frame without a timestamp (the first one of some sessions) gets its arrival time.
- **HTTP MJPEG**: multipart JPEG carries no timestamps (FFmpeg numbers the parts at a
  made-up 25 fps), so the arrival time is the capture time.

Credentials: URLs stored and shown carry none. They are inserted (percent-encoded) only
into the URL handed to FFmpeg, and every message this module produces goes through
:func:`redact`, which removes the user-info part of any URL and the password itself.
"""

from __future__ import annotations

import collections
import math
import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from urllib.parse import quote, unquote, urlsplit, urlunsplit

import av
import av.error
import numpy as np

from ..errors import VesselMotionError, VideoOpenError
from .decode import grey_from_frame

__all__ = ["STREAM_SCHEMES", "Credentials", "StreamOptions", "StreamInfo", "LiveFrame",
           "LiveStream", "StreamLost", "redact", "split_credentials", "url_with_credentials",
           "check_stream_url"]

STREAM_SCHEMES = ("rtsp", "rtsps", "http", "https")
_RTSP = ("rtsp", "rtsps")
# scheme://user[:password]@ -> scheme://***@ (any URL inside any text).
_USERINFO = re.compile(r"(?i)\b([a-z][a-z0-9+.-]*://)[^\s/@'\"]*@")


class StreamLost(VesselMotionError):
    """A live stream stopped delivering (read timeout, network error, undecodable data)."""


@dataclass(frozen=True)
class Credentials:
    """A stream log-in. ``repr`` never shows it."""

    username: str
    password: str = field(default="", repr=False)

    def __repr__(self) -> str:
        return "Credentials(<hidden>)"


def redact(text: str, secrets: tuple[str, ...] = ()) -> str:
    """``text`` with the user-info of every URL replaced by ``***`` and ``secrets`` removed.

    ``secrets`` are also removed in their percent-encoded form (as they appear in URLs).
    """
    out = _USERINFO.sub(r"\1***@", str(text))
    for secret in secrets:
        if secret:
            for form in {secret, quote(secret, safe="")}:
                out = out.replace(form, "***")
    return out


def split_credentials(url: str) -> tuple[str, Credentials | None]:
    """``(url without user-info, its credentials or None)``; percent-decoding the log-in."""
    parts = urlsplit(url.strip())
    if parts.username is None and parts.password is None:
        return urlunsplit(parts), None
    host = parts.hostname or ""
    if ":" in host:  # IPv6 literal
        host = f"[{host}]"
    netloc = host if parts.port is None else f"{host}:{parts.port}"
    creds = Credentials(unquote(parts.username or ""), unquote(parts.password or ""))
    return urlunsplit(parts._replace(netloc=netloc)), creds


def url_with_credentials(url: str, credentials: Credentials | None) -> str:
    """``url`` with ``credentials`` inserted as percent-encoded user-info (FFmpeg decodes it)."""
    if credentials is None or not credentials.username:
        return url
    parts = urlsplit(url)
    login = quote(credentials.username, safe="")
    if credentials.password:
        login += ":" + quote(credentials.password, safe="")
    return urlunsplit(parts._replace(netloc=f"{login}@{parts.netloc}"))


def check_stream_url(url: str) -> str:
    """The URL's scheme when it is a supported live stream (rtsp, rtsps, http, https) with a host.

    Raises
    ------
    VideoOpenError
        Another scheme or no host; the message shows the URL without credentials.
    """
    parts = urlsplit(url.strip())
    scheme = parts.scheme.lower()
    if scheme not in STREAM_SCHEMES or not parts.hostname:
        raise VideoOpenError(
            f"{redact(url)}: not a live stream URL; use rtsp://, rtsps:// (RTSP over TLS) or "
            "http(s):// (MJPEG) with a host, e.g. rtsp://192.0.2.10:554/stream1")
    return scheme


@dataclass(frozen=True)
class StreamOptions:
    """How a live stream is opened and read.

    Attributes
    ----------
    open_timeout_s : float
        Longest wait for the connection and the stream description, seconds.
    read_timeout_s : float
        Longest wait for data once streaming, seconds; then :class:`StreamLost`.
    rtsp_transport : {"tcp", "udp"}
        RTP over the RTSP connection (TCP: one port, no loss reordering) or UDP.
    decode_threads : int
        Slice threads of the decoder (slice threading adds no latency, frame threading would).
    anchor_frames : int
        Frames over which the RTP-to-wall-clock offset is the minimum delay (module docstring).
    """

    open_timeout_s: float = 10.0
    read_timeout_s: float = 5.0
    rtsp_transport: str = "tcp"
    decode_threads: int = 2
    anchor_frames: int = 250

    def __post_init__(self) -> None:
        if not (self.open_timeout_s > 0 and self.read_timeout_s > 0):
            raise ValueError(f"timeouts must be > 0 s, got open {self.open_timeout_s}, "
                             f"read {self.read_timeout_s}")
        if self.rtsp_transport not in ("tcp", "udp"):
            raise ValueError(f"rtsp_transport must be 'tcp' or 'udp', got {self.rtsp_transport!r}")
        if self.decode_threads < 1 or self.anchor_frames < 1:
            raise ValueError("decode_threads and anchor_frames must be >= 1")


@dataclass(frozen=True)
class StreamInfo:
    """What a connection reported: frame size (px), nominal rate (frames/s, 0 = unknown),
    codec, and where capture times come from ("pts" or "arrival")."""

    width: int
    height: int
    fps_nominal: float
    codec: str
    timestamps: str


@dataclass(frozen=True)
class LiveFrame:
    """One decoded frame of a live stream.

    Attributes
    ----------
    image : ndarray (H, W) uint8
        Full-range greyscale.
    captured_s : float
        Capture time, wall-clock UTC, POSIX seconds (module docstring).
    received_s : float
        When the frame's data arrived (before decoding), same clock.
    pts_s : float or None
        The stream's own timestamp in seconds (RTSP), None without one.
    """

    image: np.ndarray
    captured_s: float
    received_s: float
    pts_s: float | None = None


class _Anchor:
    """Sliding-window minimum of ``arrival - pts`` (a monotonic deque, O(1) per frame)."""

    def __init__(self, window: int) -> None:
        self._window = window
        self._n = 0
        self._mins: collections.deque[tuple[int, float]] = collections.deque()

    def captured(self, pts_s: float, arrival_s: float) -> float:
        offset = arrival_s - pts_s
        while self._mins and self._mins[-1][1] >= offset:
            self._mins.pop()
        self._mins.append((self._n, offset))
        while self._mins[0][0] <= self._n - self._window:
            self._mins.popleft()
        self._n += 1
        return pts_s + self._mins[0][1]


def _ffmpeg_options(scheme: str, options: StreamOptions) -> dict[str, str]:
    # A tiny probe: the stream description (SDP / multipart headers) already gives the size,
    # and FFmpeg's default 5 s analysis would deliver its frames late and in a burst.
    opts = {"analyzeduration": "0", "probesize": "32"}
    if scheme in _RTSP:
        opts["rtsp_transport"] = options.rtsp_transport
    return opts


class LiveStream:
    """One connection to a live camera stream (see the module docstring).

    Parameters
    ----------
    url : str
        rtsp://, rtsps:// or http(s):// URL without credentials.
    credentials : Credentials, optional
    options : StreamOptions
    clock : callable
        Wall-clock UTC in POSIX seconds (``time.time``); replaceable in tests.
    """

    def __init__(self, url: str, credentials: Credentials | None = None,
                 options: StreamOptions = StreamOptions(),
                 clock: Callable[[], float] = time.time) -> None:
        self._scheme = check_stream_url(url)
        self.url = url
        self._secrets = tuple(s for s in (credentials.password,) if s) if credentials else ()
        self._ffmpeg_url = url_with_credentials(url, credentials)
        self.options = options
        self._clock = clock
        self._container: av.container.InputContainer | None = None
        self._stream: av.VideoStream | None = None
        self.decode_errors = 0

    def redact(self, text: str) -> str:
        """``text`` without this stream's credentials."""
        return redact(text, self._secrets)

    def open(self) -> StreamInfo:
        """Connect and read the stream description.

        Raises
        ------
        VideoOpenError
            Refused, unreachable, unauthorised, timed out or no video stream; the message
            names the URL without credentials and FFmpeg's reason.
        """
        opts = self.options
        try:
            container = av.open(self._ffmpeg_url, mode="r", options=_ffmpeg_options(self._scheme, opts),
                                timeout=(opts.open_timeout_s, opts.read_timeout_s))
        except (av.error.FFmpegError, OSError) as err:
            reason = self.redact(getattr(err, "strerror", None) or str(err))
            raise VideoOpenError(f"{self.redact(self.url)}: cannot open the stream ({reason})") from None
        if not container.streams.video:
            container.close()
            raise VideoOpenError(f"{self.redact(self.url)}: the stream has no video")
        stream = container.streams.video[0]
        stream.codec_context.thread_type = "SLICE"
        stream.codec_context.thread_count = opts.decode_threads
        self._container, self._stream = container, stream
        rate = stream.average_rate or stream.guessed_rate
        # MJPEG's rate is FFmpeg's invention (25); only RTSP's comes from the camera.
        fps = float(rate) if rate and self._scheme in _RTSP else 0.0
        cc = stream.codec_context
        return StreamInfo(int(cc.width), int(cc.height), fps if math.isfinite(fps) else 0.0,
                          cc.name, "pts" if self._scheme in _RTSP else "arrival")

    def frames(self) -> Iterator[LiveFrame]:
        """Decoded frames until the stream ends (returns) or fails (:class:`StreamLost`)."""
        if self._container is None or self._stream is None:
            raise StreamLost(f"{self.redact(self.url)}: frames() before open()")
        stream, anchor = self._stream, _Anchor(self.options.anchor_frames)
        use_pts = self._scheme in _RTSP
        try:
            for packet in self._container.demux(stream):
                # Arrival is when the data came, before decoding: latency includes decoding.
                arrival = self._clock()
                for vframe in self._decode(packet):
                    yield self._live_frame(vframe, stream, arrival, anchor if use_pts else None)
        except av.error.FFmpegError as err:
            reason = self.redact(getattr(err, "strerror", None) or str(err))
            raise StreamLost(f"{self.redact(self.url)}: stream lost ({reason})") from None

    def _decode(self, packet: av.Packet) -> list[av.VideoFrame]:
        try:
            decoded = packet.decode()
        except av.error.FFmpegError:
            # A damaged packet costs its picture, not the connection.
            self.decode_errors += 1
            return []
        good = [f for f in decoded if not f.is_corrupt]
        self.decode_errors += len(decoded) - len(good)
        return good

    def _live_frame(self, vframe: av.VideoFrame, stream: av.VideoStream, arrival: float,
                    anchor: _Anchor | None) -> LiveFrame:
        image = grey_from_frame(vframe)
        if anchor is None or vframe.pts is None or stream.time_base is None:
            return LiveFrame(image, arrival, arrival, None)
        pts_s = float(vframe.pts * stream.time_base)
        return LiveFrame(image, anchor.captured(pts_s, arrival), arrival, pts_s)

    def close(self) -> None:
        """Close the connection (idempotent)."""
        container, self._container, self._stream = self._container, None, None
        if container is not None:
            try:
                container.close()
            except av.error.FFmpegError:
                pass  # closing a dead connection has nothing left to release

    def __enter__(self) -> LiveStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
