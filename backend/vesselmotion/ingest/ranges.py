"""Cutting a recording into frame ranges that workers measure in parallel.

:func:`index_stream` counts a video's frames and finds its keyframes from the packets alone;
:func:`plan_ranges` cuts the frames into consecutive ranges, moving each cut onto a nearby
keyframe so a range decodes nothing before its first frame; :func:`video_frames` delivers the
frames of one range. How each range starts from a pose it can trust, so that the ranges agree
with one another and with ``vesselmotion process``, is :mod:`vesselmotion.ingest.range_start`.

Frame numbers after a seek are exact only for constant-rate video
(:mod:`vesselmotion.ingest.decode`): :func:`index_stream` reports variable-rate files, which
are then processed as one range, and :func:`video_frames` refuses a seek into one.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import VideoOpenError
from .decode import MAX_GAP_FILL_S, video_packets
from .frames import Frame
from .pipeline import prefetched
from .probe import nominal_rate, open_video_container
from .sources import VideoFileSource

__all__ = ["StreamIndex", "index_stream", "plan_ranges", "video_frames"]

# Frame rates are ratios of small integers (25, 30000/1001): this recovers them from floats.
_MAX_RATE_DENOMINATOR = 100_000


@dataclass(frozen=True)
class StreamIndex:
    """What one pass over a video's packets (no decoding) tells.

    Attributes
    ----------
    n_frames : int
        Frames of the stream, numbered as the decoder numbers them (last index + 1; frames
        the container lost inside a constant-rate stream count; for variable rate, packets).
    keyframes : tuple of int
        Indices of the keyframes (where a seek lands without decoding from further back);
        only ``(0,)`` for variable rate, which is never split.
    fps : float
        Average frame rate, frames/s (0.0 when the container states none).
    constant_rate : bool
        Every timestamp lies on the average rate's grid: frame numbers after a seek are exact.
    """

    n_frames: int
    keyframes: tuple[int, ...]
    fps: float
    constant_rate: bool


def index_stream(path: str | Path) -> StreamIndex:
    """Count the frames and find the keyframes of a video by demuxing it (no decoding).

    About 100 k packets/s (an hour at 25 fps in ~1 s); the indices follow the decoder's
    numbering, ``round((pts - start) * time_base * rate)``.

    Raises
    ------
    VideoOpenError
        The file cannot be opened or has no video stream.
    """
    container, stream = open_video_container(path)
    try:
        rate = nominal_rate(stream)
        start, time_base = stream.start_time, Fraction(stream.time_base)
        pts_keys = [(p.pts, p.is_keyframe) for p in video_packets(container, stream)
                    if p.pts is not None]
    finally:
        container.close()
    if rate is None or not pts_keys:
        return StreamIndex(len(pts_keys), (0,) if pts_keys else (), 0.0, False)
    origin = start if start is not None else min(pts for pts, _ in pts_keys)
    period = 1 / (rate * time_base)  # ticks per frame
    tolerance = Fraction(1, 2) + period / 20
    max_gap = math.ceil(MAX_GAP_FILL_S * rate)
    pts_keys.sort()  # decode order -> presentation order, as the decoder delivers them
    indices, on_grid = [], True
    for pts, _ in pts_keys:
        k = round((pts - origin) / period)
        # The decoder's clock (FrameClock) stops trusting the grid at an off-grid
        # timestamp, a repeated or backward index, or a jump beyond MAX_GAP_FILL_S.
        on_grid &= abs(pts - origin - k * period) <= tolerance
        on_grid &= not indices or indices[-1] < k <= indices[-1] + 1 + max_gap
        indices.append(k)
    if not on_grid:
        # The decoder then counts frames one by one: as many as there are packets.
        return StreamIndex(len(pts_keys), (0,), float(rate), False)
    keyframes = sorted({k for k, (_, key) in zip(indices, pts_keys) if key})
    return StreamIndex(max(indices) + 1, tuple(keyframes), float(rate), True)


def plan_ranges(n_frames: int, n_ranges: int, keyframes: Sequence[int] = (),
                snap_share: float = 0.25) -> tuple[tuple[int, int], ...]:
    """Cut frames ``[0, n_frames)`` into up to ``n_ranges`` consecutive ranges.

    The cuts are equal, each moved to the nearest keyframe within ``snap_share`` of a
    range's length when there is one there: a range that starts on a keyframe decodes
    nothing before its first frame.

    Returns
    -------
    tuple of (start, end)
        ``end`` exclusive; ``()`` when there is no frame. Never more ranges than frames.
    """
    if n_frames < 0 or n_ranges < 1:
        raise ValueError(f"need n_frames >= 0 and n_ranges >= 1, got {n_frames} and {n_ranges}")
    if n_frames == 0:
        return ()
    n = min(n_ranges, n_frames)
    length = n_frames / n
    keys = np.asarray(sorted(k for k in keyframes if 0 < k < n_frames), dtype=float)
    cuts = [0]
    for i in range(1, n):
        ideal = round(i * length)
        if keys.size:
            nearest = int(keys[np.argmin(np.abs(keys - ideal))])
            if abs(nearest - ideal) <= snap_share * length:
                ideal = nearest
        if cuts[-1] < ideal < n_frames:
            cuts.append(ideal)
    cuts.append(n_frames)
    return tuple(zip(cuts[:-1], cuts[1:]))


def video_frames(path: str | Path, fps: float, first: int, end: int | None) -> Iterator[Frame]:
    """Frames ``first <= index < end`` of a constant-rate video, decoded in a background thread.

    Seeks to the exact time of frame ``first`` (the rate as a fraction: 29.97... is
    30000/1001), so a range that starts on a keyframe decodes nothing before it; frame
    numbers after a seek are checked against ``index / fps``.

    Raises
    ------
    VideoOpenError
        The file cannot be opened, or a frame's time is off the rate's grid after a seek
        (variable frame rate: the frame numbers would be estimates).
    """
    start_s = None
    if first > 0 and fps > 0:
        start_s = first / Fraction(fps).limit_denominator(_MAX_RATE_DENOMINATOR)
    with VideoFileSource(path, start_s=start_s) as source:
        for fr in prefetched(source):
            if end is not None and fr.index >= end:
                return
            if fr.index < first:
                continue
            if start_s is not None and abs(fr.t_s * fps - fr.index) > 0.5:
                raise VideoOpenError(f"{path}: frame {fr.index} is at {fr.t_s:.6f} s, off the "
                                     f"{fps:g} frames/s grid: a variable-rate video cannot be split "
                                     "into ranges; process it as one range")
            yield fr
