"""Frame sources with real timestamps: video files, image folders and glob patterns.

Every source is an iterable of :class:`Frame` in presentation order. A frame that cannot be
decoded is not skipped: it comes out with ``image=None`` and ``status="decode_error"`` so the
motions file can say so, and the run goes on to the end of the source. A picture the decoder
flags as corrupt (errors concealed from neighbouring data) is a ``decode_error`` too: its
pixels are partly invented.

Times (../shared/formats.md): for video files ``t_s`` comes from the container's presentation
timestamps, relative to the start of the video stream (variable frame rate is safe); for image
sequences ``t_s = index / fps``. How video frames are numbered is explained in
:mod:`vesselmotion.ingest.decode`; selection by ``start_s``, ``end_s``, ``step`` in
:mod:`vesselmotion.ingest.frames`. Live streams (rtsp://...) are not sources of this module.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from fractions import Fraction
from pathlib import Path
from typing import TypeVar

import av
import av.error

from vesselmotion.errors import VideoOpenError
from vesselmotion.ingest.decode import FrameClock, decoded_slots, grey_from_frame, video_packets
from vesselmotion.ingest.frames import Frame, FrameSelection, FrameSource
from vesselmotion.ingest.images import GLOB_CHARS, IMAGE_SUFFIXES, ImageSequenceSource
from vesselmotion.ingest.probe import VideoInfo, nominal_rate, open_video_container, probe_video

__all__ = [
    "Frame",
    "FrameSelection",
    "FrameSource",
    "VideoFileSource",
    "ImageSequenceSource",
    "IMAGE_SUFFIXES",
    "open_source",
    "VideoInfo",
    "probe_video",
]

# How far before the requested start successive seeks aim (s): containers without an index
# (MPEG-TS) land near the time asked for, often just after the keyframe needed.
_SEEK_BACKOFFS_S = (0.0, 2.0, 10.0, 60.0)
_T = TypeVar("_T")


class VideoFileSource(FrameSource):
    """Frames of a video file decoded with PyAV, greyscale, times from the timestamps.

    Parameters
    ----------
    path : str or Path
        Any file FFmpeg reads (MP4, MKV, MPEG-TS, AVI...).
    start_s, end_s : float, optional
        Time window in seconds from the start of the video stream (see the module docstring).
        A start seeks to the keyframe before it and decodes forward.
    step : int
        Deliver every ``step``-th frame of the window.
    threads : bool
        Let FFmpeg decode with slice and frame threads (fastest); False for one thread.
    colour : bool
        Also deliver the BGR image in ``Frame.colour``.

    Raises
    ------
    VideoOpenError
        At construction, when the file cannot be opened or its first frame does not decode.
    """

    def __init__(
        self,
        path: str | Path,
        start_s: float | None = None,
        end_s: float | None = None,
        step: int = 1,
        threads: bool = True,
        *,
        colour: bool = False,
    ) -> None:
        super().__init__()
        self.selection = FrameSelection(start_s, end_s, step)
        self._path = str(path)
        self._info = probe_video(self._path)
        self._threads = threads
        self._colour = colour

    @property
    def info(self) -> VideoInfo:
        return self._info

    def _frames(self, epoch: int) -> Iterator[Frame]:
        container, stream, packets, first_index = self._open_at_start()
        try:
            rate = nominal_rate(stream)
            clock = FrameClock(stream.time_base, stream.start_time, rate, first_index)
            placed = _placed(decoded_slots(packets, stream.codec_context), clock)
            for index, t_s, vframe in self.selection.select(placed):
                if self.closed_since(epoch):
                    return
                yield self._frame(index, t_s, vframe)
        finally:
            container.close()

    def _open(self) -> tuple[av.container.InputContainer, av.VideoStream]:
        container, stream = open_video_container(self._path)
        stream.codec_context.thread_type = "AUTO" if self._threads else "NONE"
        stream.codec_context.thread_count = 0 if self._threads else 1
        return container, stream

    def _open_at_start(
        self,
    ) -> tuple[av.container.InputContainer, av.VideoStream, Iterator[av.Packet], int | None]:
        """Open, positioned at the keyframe at or before ``start_s`` when a seek finds one.

        Returns the container, stream, packet iterator and the index of the first slot
        (0 from the stream start, None after a seek). When no seek lands on a keyframe at or
        before the start (MPEG-TS seeks by bytes and can overshoot), the file is decoded from
        the start and the frames before ``start_s`` are dropped.
        """
        container, stream = self._open()
        start_s = self.selection.start_s
        if start_s and stream.start_time is not None and nominal_rate(stream) is not None:
            target = stream.start_time + math.floor(Fraction(start_s) / stream.time_base)
            packets = _seek_keyframe(container, stream, target)
            if packets is not None:
                return container, stream, packets, None
            container.close()
            container, stream = self._open()
        return container, stream, video_packets(container, stream), 0

    def _frame(self, index: int, t_s: float, vframe: av.VideoFrame | None) -> Frame:
        if vframe is None or vframe.is_corrupt:
            return Frame(index, t_s, None, "decode_error")
        colour = vframe.to_ndarray(format="bgr24") if self._colour else None
        return Frame(index, t_s, grey_from_frame(vframe), "ok", colour)


def _chain(head: list[_T], rest: Iterator[_T]) -> Iterator[_T]:
    yield from head
    yield from rest


def _seek_keyframe(
    container: av.container.InputContainer, stream: av.VideoStream, target: int
) -> Iterator[av.Packet] | None:
    """Packets from a keyframe at or before pts ``target``, or None if no seek finds one.

    Seeks further back after each overshoot (_SEEK_BACKOFFS_S); packets before the first
    keyframe after a seek are dropped, since they cannot be decoded without their reference.
    """
    for backoff_s in _SEEK_BACKOFFS_S:
        seek_pts = max(stream.start_time, target - math.ceil(backoff_s / stream.time_base))
        try:
            container.seek(seek_pts, stream=stream, backward=True, any_frame=False)
        except av.error.FFmpegError:
            return None
        packets = video_packets(container, stream)
        keyframe = _first_keyframe(packets, target + math.ceil(1 / stream.time_base))
        if keyframe is not None and keyframe.pts <= target:
            return _chain([keyframe], packets)
        if seek_pts == stream.start_time:
            return None
    return None


def _first_keyframe(packets: Iterator[av.Packet], give_up_pts: int) -> av.Packet | None:
    """The next keyframe packet with a timestamp; None once packets pass ``give_up_pts``."""
    for packet in packets:
        if packet.pts is None:
            continue
        if packet.is_keyframe:
            return packet
        if packet.pts > give_up_pts:
            return None
    return None


def _placed(
    slots: Iterable[tuple[int | None, av.VideoFrame | None]], clock: FrameClock
) -> Iterator[tuple[int, float, av.VideoFrame | None]]:
    """``(index, t_s, frame)`` for every slot and every gap the clock finds before it."""
    for pts, vframe in slots:
        for index, t_s, is_gap in clock.place(pts):
            yield index, t_s, None if is_gap else vframe


def open_source(
    spec: str | Path,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    step: int = 1,
    *,
    colour: bool = False,
) -> FrameSource:
    """Open a video file, an image folder or a glob pattern of images as a frame source.

    Parameters
    ----------
    spec : str or Path
        A video file path, a folder of images, or a glob pattern (``"frames/img_*.png"``).
    fps : float, optional
        Required for image sequences; must not be given for a video (its times come from
        its timestamps).
    start_s, end_s, step, colour
        As for :class:`VideoFileSource`.

    Raises
    ------
    VideoOpenError
        A URL (open_source takes files, folders and globs only), fps with a video, or any
        reason the source cannot be opened.
    """
    text = str(spec)
    if "://" in text:
        raise VideoOpenError(
            f"{text}: open_source takes video files, image folders and glob patterns, not URLs"
        )
    path = Path(text)
    if path.is_dir() or (GLOB_CHARS.search(text) and not path.exists()):
        return ImageSequenceSource(text, fps, start_s, end_s, step, colour=colour)
    if fps is not None:
        raise VideoOpenError(
            f"{text}: fps is for image sequences; a video's times come from its timestamps"
        )
    return VideoFileSource(text, start_s, end_s, step, colour=colour)
