"""Image folders and glob patterns as frame sources (``t_s = index / fps``)."""

from __future__ import annotations

import glob
import math
import re
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from vesselmotion.errors import VideoOpenError
from vesselmotion.ingest.frames import Frame, FrameSelection, FrameSource
from vesselmotion.ingest.probe import VideoInfo

__all__ = ["IMAGE_SUFFIXES", "GLOB_CHARS", "ImageSequenceSource"]

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp"}
)
GLOB_CHARS = re.compile(r"[*?\[]")


def _natural_key(path: str) -> tuple:
    """Sort key that orders numbers by value: img2.png before img10.png."""
    parts = re.split(r"(\d+)", path)
    return tuple(int(part) if part.isdigit() else part.lower() for part in parts)


def _list_images(spec: str) -> list[str]:
    """Image files of a folder (by suffix) or of a glob pattern (every match), natural order."""
    folder = Path(spec)
    if folder.is_dir():
        files = [
            str(p) for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
        ]
        what = f"no image files ({', '.join(sorted(IMAGE_SUFFIXES))}) in folder {spec}"
    elif GLOB_CHARS.search(spec):
        files = [p for p in glob.glob(spec) if Path(p).is_file()]
        what = f"no files match the pattern {spec}"
    else:
        raise VideoOpenError(f"{spec}: no such folder (give a folder or a glob pattern)")
    if not files:
        raise VideoOpenError(what)
    return sorted(files, key=_natural_key)


def _read_image(path: str, colour: bool) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(grey, BGR or None); (None, None) when OpenCV cannot decode the file."""
    if not colour:
        return cv2.imread(path, cv2.IMREAD_GRAYSCALE), None
    bgr = cv2.imread(path, cv2.IMREAD_COLOR)
    if bgr is None:
        return None, None
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), bgr


class ImageSequenceSource(FrameSource):
    """Frames from numbered image files, ``t_s = index / fps``.

    Parameters
    ----------
    pattern_or_folder : str or Path
        A folder (its image files by suffix, natural order) or a glob pattern (``"run/*.png"``).
    fps : float
        Frame rate of the sequence in frames/s (> 0); images carry no timestamps.
    start_s, end_s, step
        Selection as for :class:`VideoFileSource`.
    colour : bool
        Also deliver the BGR image in ``Frame.colour``.

    Raises
    ------
    VideoOpenError
        No fps, no such folder, no images, or none of them readable.
    """

    def __init__(
        self,
        pattern_or_folder: str | Path,
        fps: float | None,
        start_s: float | None = None,
        end_s: float | None = None,
        step: int = 1,
        *,
        colour: bool = False,
    ) -> None:
        spec = str(pattern_or_folder)
        if fps is None or not (isinstance(fps, int | float) and math.isfinite(fps) and fps > 0):
            raise VideoOpenError(
                f"{spec}: an image sequence needs its frame rate: give fps > 0 (got {fps!r})"
            )
        super().__init__()
        self.selection = FrameSelection(start_s, end_s, step)
        self._files = _list_images(spec)
        self._fps = float(fps)
        self._colour = colour
        self._info = self._describe(spec)

    def _describe(self, spec: str) -> VideoInfo:
        for path in self._files:
            grey, _ = _read_image(path, colour=False)
            if grey is not None:
                n = len(self._files)
                height, width = grey.shape
                return VideoInfo(spec, width, height, self._fps, n, n / self._fps, "images")
        raise VideoOpenError(f"{spec}: none of the {len(self._files)} image files can be read")

    @property
    def info(self) -> VideoInfo:
        return self._info

    @property
    def files(self) -> tuple[str, ...]:
        """The image files in frame order (index i is files[i])."""
        return tuple(self._files)

    def _frames(self, epoch: int) -> Iterator[Frame]:
        timed = ((i, i / self._fps, path) for i, path in enumerate(self._files))
        for index, t_s, path in self.selection.select(timed):
            if self.closed_since(epoch):
                return
            grey, bgr = _read_image(path, self._colour)
            if grey is None:
                yield Frame(index, t_s, None, "decode_error")
            else:
                yield Frame(index, t_s, grey, "ok", bgr)
