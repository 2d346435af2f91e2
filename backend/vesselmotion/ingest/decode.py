"""PyAV decoding that never stops on bad data, and the clock that numbers the frames.

Three pieces, used by :class:`~vesselmotion.ingest.sources.VideoFileSource`:

- :func:`video_packets` demuxes one video stream and carries on past demuxer errors;
- :func:`decoded_slots` decodes them and yields every picture the container announced, in
  presentation order: ``(pts, frame)``, with ``frame=None`` for a packet that never came out
  of the decoder (decoder error, damaged data);
- :class:`FrameClock` turns presentation timestamps into ``(index, t_s)`` and reports the
  frames a constant-rate stream lost inside the container as gaps.

How frames are numbered (``index``)
-----------------------------------
``t_s = (pts - stream.start_time) * time_base``, exactly, for every frame. While every
timestamp so far lies on the grid of the stream's average rate (within 5 % of a frame
period plus half a tick), the stream is taken as constant-rate and
``index = round((pts - start) * time_base * rate)``: exact integers 0..N-1, also after a seek
and after frames were lost (the lost ones come out as gaps, i.e. ``decode_error`` frames).
The first timestamp off the grid (a variable-rate file), a backward jump or a forward jump of
more than ``MAX_GAP_FILL_S`` ends that: from then on frames are counted one by one. Such
counts are exact from the start of the stream; after a seek into a variable-rate file the
count starts from the grid estimate of the first frame, so indices are then approximate.
A picture without any timestamp (raw elementary streams) gets ``t_s = index / rate`` (NaN when
the stream states no rate either).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Iterator
from fractions import Fraction

import av
import av.error
import cv2
import numpy as np

__all__ = ["MAX_GAP_FILL_S", "FrameClock", "video_packets", "decoded_slots", "grey_from_frame"]

MAX_GAP_FILL_S = 60.0
"""A constant-rate stream whose timestamps jump further than this is taken to have a
timestamp discontinuity (camera restart, MPEG-TS wrap), not this many lost frames."""

# av_read_frame can fail several times over one damaged region and then resync; a file
# that keeps failing at the same place is treated as ending there.
_MAX_CONSECUTIVE_DEMUX_ERRORS = 64

# 8-bit formats whose plane 0 is the luma (Y') plane: reading it is cheaper than swscale.
_LUMA_PLANE_FORMATS = frozenset(
    {"yuv420p", "yuv422p", "yuv444p", "yuv411p", "yuv410p", "yuv440p", "nv12", "nv21",
     "yuvj420p", "yuvj422p", "yuvj444p", "yuvj440p", "yuvj411p", "gray"}
)
_AVCOL_RANGE_MPEG = 1
_AVCOL_RANGE_JPEG = 2

# Limited ("MPEG", 16..235) to full range (0..255) luma, as swscale does for format="gray".
_LIMITED_TO_FULL_LUT = np.clip(np.round((np.arange(256) - 16) * 255 / 219), 0, 255).astype(
    np.uint8
)


def video_packets(
    container: av.container.InputContainer, stream: av.VideoStream
) -> Iterator[av.Packet]:
    """Yield the stream's data packets; skip demuxer errors until the file resyncs or ends.

    Empty (flush) packets are not yielded: :func:`decoded_slots` flushes the decoder itself.
    """
    n_errors = 0
    while n_errors <= _MAX_CONSECUTIVE_DEMUX_ERRORS:
        try:
            for packet in container.demux(stream):
                n_errors = 0
                if packet.size:
                    yield packet
            return
        except av.error.FFmpegError:
            n_errors += 1


def _timestamp(frame: av.VideoFrame) -> int | None:
    return frame.pts if frame.pts is not None else frame.best_effort_timestamp


def _decode(codec: av.VideoCodecContext, packet: av.Packet | None) -> list[av.VideoFrame]:
    try:
        return codec.decode(packet)
    except av.error.FFmpegError:
        # The packet's timestamp stays pending and is reported as an undecoded slot.
        return []


def _matched(pending: list[int], frame: av.VideoFrame) -> Iterator[tuple[int | None, object]]:
    """Slots up to and including ``frame``: pending packets older than it never decoded."""
    pts = _timestamp(frame)
    while pending and pts is not None and pending[0] < pts:
        yield heapq.heappop(pending), None
    if pending and pending[0] == pts:
        heapq.heappop(pending)
    yield pts, frame


def decoded_slots(
    packets: Iterable[av.Packet], codec: av.VideoCodecContext
) -> Iterator[tuple[int | None, av.VideoFrame | None]]:
    """Decode ``packets`` and yield ``(pts, frame)`` for every announced picture, in pts order.

    A packet whose picture never leaves the decoder is yielded as ``(packet.pts, None)`` once
    a later picture (or the end of the stream) shows it will not come. Pictures come out of
    the decoder in presentation order, which is what makes this matching sound.
    """
    pending: list[int] = []
    for packet in packets:
        if packet.pts is not None and not packet.is_discard:
            heapq.heappush(pending, packet.pts)
        for frame in _decode(codec, packet):
            yield from _matched(pending, frame)
    for frame in _decode(codec, None):
        yield from _matched(pending, frame)
    while pending:
        yield heapq.heappop(pending), None


class FrameClock:
    """Frame numbers and times from presentation timestamps (see the module docstring).

    Parameters
    ----------
    time_base : Fraction
        Seconds per pts tick.
    start_pts : int or None
        The stream's first timestamp (t_s = 0 there); None to take the first one placed.
    rate : Fraction or None
        The stream's average frame rate, frames/s; None when unknown (frames are counted).
    first_index : int or None
        Index of the first slot to come: 0 when decoding from the start of the stream, None
        after a seek (the index is then derived from the first timestamp).
    """

    def __init__(
        self,
        time_base: Fraction,
        start_pts: int | None,
        rate: Fraction | None,
        first_index: int | None,
    ) -> None:
        self._tb = Fraction(time_base)
        self._start = start_pts
        self._period = 1 / (Fraction(rate) * self._tb) if rate else None  # ticks per frame
        self._rate = Fraction(rate) if rate else None
        self._on_grid = self._period is not None
        self._next = first_index
        if self._period is not None:
            self._tolerance = Fraction(1, 2) + self._period / 20
            self._max_gap = math.ceil(MAX_GAP_FILL_S * self._rate)

    @property
    def constant_rate(self) -> bool:
        """True while every timestamp so far lay on the average-rate grid."""
        return self._on_grid

    def place(self, pts: int | None) -> list[tuple[int, float, bool]]:
        """Number the slot with timestamp ``pts``.

        Returns
        -------
        list of (index, t_s, is_gap)
            The frames lost before this one (``is_gap`` True, constant-rate streams only),
            then this one.
        """
        if pts is None:
            index = self._next if self._next is not None else 0
            self._next = index + 1
            t_s = float(index / self._rate) if self._rate else math.nan
            return [(index, t_s, False)]
        if self._start is None:
            self._start = pts
        rel = pts - self._start
        grid_index = self._grid_index(rel)
        if grid_index is not None:
            start = grid_index if self._next is None else self._next
            placed = [(j, float(j / self._rate), True) for j in range(start, grid_index)]
            index = grid_index
        else:
            placed = []
            index = self._next if self._next is not None else self._estimate(rel)
        self._next = index + 1
        placed.append((index, float(rel * self._tb), False))
        return placed

    def _grid_index(self, rel: int) -> int | None:
        if not self._on_grid:
            return None
        k = round(rel / self._period)
        off_grid = abs(rel - k * self._period) > self._tolerance
        jumped = self._next is not None and not (self._next <= k <= self._next + self._max_gap)
        if off_grid or jumped:
            self._on_grid = False
            return None
        return k

    def _estimate(self, rel: int) -> int:
        return max(0, round(rel / self._period)) if self._period else 0


def grey_from_frame(frame: av.VideoFrame) -> np.ndarray:
    """Full-range 8-bit greyscale (luma) of a decoded frame, shape (H, W), C-contiguous.

    For 8-bit YUV the luma plane is read in place (limited-range 16..235 is stretched to
    0..255 through a lookup table, as swscale does); other formats go through swscale.
    Measured: plane + LUT is faster than ``to_ndarray(format="gray")`` on 1080p H.264.
    """
    fmt = frame.format.name
    if fmt not in _LUMA_PLANE_FORMATS:
        return frame.to_ndarray(format="gray")
    plane = frame.planes[0]
    rows = np.frombuffer(plane, np.uint8, count=plane.line_size * frame.height)
    luma = rows.reshape(frame.height, plane.line_size)[:, : frame.width]
    full_range = (
        frame.color_range == _AVCOL_RANGE_JPEG
        or fmt.startswith("yuvj")
        or (fmt == "gray" and frame.color_range != _AVCOL_RANGE_MPEG)
    )
    if full_range:
        return luma.copy()
    return cv2.LUT(luma, _LIMITED_TO_FULL_LUT)
