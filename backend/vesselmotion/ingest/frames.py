"""The frame-source interface: :class:`Frame`, :class:`FrameSelection`, :class:`FrameSource`.

Selection (``start_s``, ``end_s``, ``step``): the frames with ``start_s <= t_s < end_s``
(1 ns of slack for decimal inputs), then every ``step``-th by index, counted from the index
of the first frame at or after ``start_s``. Colour images are BGR (OpenCV's order).
"""

from __future__ import annotations

import math
import weakref
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from vesselmotion.ingest.probe import VideoInfo

__all__ = ["STATUSES", "Frame", "FrameSelection", "FrameSource"]

STATUSES = ("ok", "decode_error")
_TIME_SLACK_S = 1e-9
_T = TypeVar("_T")


@dataclass(frozen=True)
class Frame:
    """One frame of a source.

    Attributes
    ----------
    index : int
        Position in the source's full frame sequence (frames that failed to decode count).
    t_s : float
        Time in seconds from the start of the source.
    image : ndarray (H, W) uint8 or None
        Greyscale (full-range luma); None when the frame could not be decoded.
    status : str
        ``"ok"`` or ``"decode_error"``.
    colour : ndarray (H, W, 3) uint8 or None
        BGR image, only when the source was asked for colour.
    """

    index: int
    t_s: float
    image: np.ndarray | None
    status: str = "ok"
    colour: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")
        if self.status == "decode_error":
            if self.image is not None or self.colour is not None:
                raise ValueError("a decode_error frame carries no image")
            return
        if self.image is None or self.image.ndim != 2 or self.image.dtype != np.uint8:
            raise ValueError("an ok frame needs image as a (H, W) uint8 array")
        if self.colour is not None and self.colour.shape != (*self.image.shape, 3):
            raise ValueError(
                f"colour must have shape {(*self.image.shape, 3)}, got {self.colour.shape}"
            )


@dataclass(frozen=True)
class FrameSelection:
    """Which frames of a source to deliver: ``start_s <= t_s < end_s``, every ``step``-th."""

    start_s: float | None = None
    end_s: float | None = None
    step: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.step, bool) or not isinstance(self.step, int) or self.step < 1:
            raise ValueError(f"step must be an integer >= 1, got {self.step!r}")
        for name in ("start_s", "end_s"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number of seconds >= 0, got {value}")
        if self.start_s is not None and self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s ({self.end_s}) must be after start_s ({self.start_s})")

    def select(self, items: Iterable[tuple[int, float, _T]]) -> Iterator[tuple[int, float, _T]]:
        """Filter ``(index, t_s, payload)`` items given in time order; stops at ``end_s``."""
        first_index = None
        for index, t_s, payload in items:
            if self.start_s is not None and t_s < self.start_s - _TIME_SLACK_S:
                continue
            if self.end_s is not None and t_s >= self.end_s - _TIME_SLACK_S:
                return
            if first_index is None:
                first_index = index
            if (index - first_index) % self.step == 0:
                yield index, t_s, payload


class FrameSource(ABC):
    """An iterable of :class:`Frame` with a description; use it as a context manager.

    Subclasses implement :attr:`info` and :meth:`_frames` and call ``super().__init__()``.
    Each ``iter(source)`` is a fresh pass over the selected frames; :meth:`close` ends every
    pass in progress (from the consuming thread at once, from another thread at the next
    frame) and releases what they hold.
    """

    def __init__(self) -> None:
        self._epoch = 0
        self._passes: weakref.WeakSet = weakref.WeakSet()

    @property
    @abstractmethod
    def info(self) -> VideoInfo:
        """Size, nominal rate, frame-count estimate, duration and codec of the source."""

    @abstractmethod
    def _frames(self, epoch: int) -> Iterator[Frame]:
        """Generate the selected frames in time order; stop once ``self.closed_since(epoch)``
        and release files and decoders in a ``finally``."""

    def __iter__(self) -> Iterator[Frame]:
        frames = self._frames(self._epoch)
        self._passes.add(frames)
        return frames

    def closed_since(self, epoch: int) -> bool:
        """True when :meth:`close` was called after the pass that started at ``epoch``."""
        return self._epoch != epoch

    def close(self) -> None:
        """End the passes in progress; a later ``iter(source)`` starts afresh."""
        self._epoch += 1
        for frames in list(self._passes):
            try:
                frames.close()
            except ValueError:
                pass  # running in another thread: it sees closed_since() at its next frame

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
