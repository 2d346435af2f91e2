"""Opening video files with PyAV and describing them (:class:`VideoInfo`, :func:`probe_video`).

Every way this module can fail to open a file ends in :class:`~vesselmotion.errors.VideoOpenError`
whose message names the path and the reason ("no such file", "no video stream", "Invalid data
found when processing input", ...), so the CLI and the upload endpoint can show it as is.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import av.error

from vesselmotion.errors import VideoOpenError

__all__ = ["VideoInfo", "probe_video", "open_video_container", "nominal_rate"]

# Enough packets to get past leading non-picture data (parameter sets, a damaged head)
# without reading a whole undecodable file.
_PROBE_MAX_PACKETS = 500


@dataclass(frozen=True)
class VideoInfo:
    """What is known about a frame source before (or without) decoding all of it.

    Attributes
    ----------
    path : str
        The file, folder or glob pattern the frames come from.
    width, height : int
        Frame size in pixels.
    fps_nominal : float
        The source's average frame rate in frames/s (the image-sequence rate for image
        folders); 0.0 when the container states none. Times never come from it for video.
    n_frames_estimate : int
        Frame count from the container header, or duration x rate when the header has none.
    duration_s : float
        Duration in seconds from the container (0.0 when unknown).
    codec : str
        Decoder name (``"h264"``, ``"mpeg4"``...) or ``"images"`` for image sequences.
    """

    path: str
    width: int
    height: int
    fps_nominal: float
    n_frames_estimate: int
    duration_s: float
    codec: str

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"width and height must be positive, got {self.width}x{self.height}")
        if self.fps_nominal < 0 or self.n_frames_estimate < 0 or self.duration_s < 0:
            raise ValueError("fps_nominal, n_frames_estimate and duration_s must be >= 0")


def open_video_container(path: str | Path) -> tuple[av.container.InputContainer, av.VideoStream]:
    """Open ``path`` with PyAV and return the container and its first video stream.

    Raises
    ------
    VideoOpenError
        The file is missing, is a folder, is not a media file, or has no video stream.
    """
    name = str(path)
    try:
        container = av.open(name, mode="r", metadata_errors="ignore")
    except FileNotFoundError as err:
        raise VideoOpenError(f"{name}: no such file") from err
    except IsADirectoryError as err:
        raise VideoOpenError(f"{name}: is a folder, not a video file") from err
    except av.error.FFmpegError as err:
        reason = err.strerror or str(err)
        raise VideoOpenError(f"{name}: cannot be opened as a video ({reason})") from err
    except OSError as err:
        raise VideoOpenError(f"{name}: cannot be read ({err.strerror or err})") from err
    if not container.streams.video:
        container.close()
        raise VideoOpenError(f"{name}: no video stream in this file")
    return container, container.streams.video[0]


def nominal_rate(stream: av.VideoStream) -> Fraction | None:
    """The stream's average frame rate (frames/s) as an exact fraction, or None if unknown.

    The container's average rate comes first (exact for constant-rate MP4: 30000/1001);
    FFmpeg's guess from the first timestamps is the fallback (MPEG-TS, Matroska).
    """
    for rate in (stream.average_rate, stream.guessed_rate):
        if rate is not None and rate > 0:
            return Fraction(rate)
    return None


def _duration_s(container: av.container.InputContainer, stream: av.VideoStream) -> float:
    if stream.duration and stream.time_base is not None:
        return float(stream.duration * stream.time_base)
    if container.duration:
        return container.duration / av.time_base
    return 0.0


def _first_frame(container: av.container.InputContainer, stream: av.VideoStream) -> av.VideoFrame:
    """Decode the first picture; VideoOpenError if none comes out of the first packets."""
    last_error = "no picture could be decoded"
    for n_packets, packet in enumerate(container.demux(stream)):
        if n_packets > _PROBE_MAX_PACKETS:
            break
        try:
            frames = packet.decode()
        except av.error.FFmpegError as err:
            last_error = err.strerror or str(err)
            continue
        if frames:
            return frames[0]
    raise VideoOpenError(f"{container.name}: video stream cannot be decoded ({last_error})")


def probe_video(path: str | Path) -> VideoInfo:
    """Describe a video file after really decoding its first frame.

    Parameters
    ----------
    path : str or Path
        A video file PyAV/FFmpeg can read.

    Returns
    -------
    VideoInfo
        Size from the decoded frame; rate, frame count, duration and codec from the container.

    Raises
    ------
    VideoOpenError
        The file cannot be opened, has no video stream, or its first frame does not decode.
    """
    container, stream = open_video_container(path)
    try:
        try:
            frame = _first_frame(container, stream)
        except av.error.FFmpegError as err:
            reason = err.strerror or str(err)
            raise VideoOpenError(f"{path}: video stream cannot be read ({reason})") from err
        rate = nominal_rate(stream)
        fps = float(rate) if rate is not None else 0.0
        duration_s = _duration_s(container, stream)
        n_frames = stream.frames if stream.frames > 0 else round(duration_s * fps)
        return VideoInfo(
            path=str(path),
            width=frame.width,
            height=frame.height,
            fps_nominal=fps,
            n_frames_estimate=int(n_frames),
            duration_s=duration_s,
            codec=stream.codec_context.name,
        )
    finally:
        container.close()
