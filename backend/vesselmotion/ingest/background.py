"""A still scene's background plate: the scene without the targets, as the tracker sees it.

In a laboratory's static tests the camera and the floor or basin stay put while the model is
moved between positions; a few seconds filmed (or one photograph taken) with the model out
of view give the background beside every silhouette. The tracker uses it to take the
background's texture out of the silhouettes' edge profiles
(:func:`~vesselmotion.vision.edges.measure_edges` ``background``). Frames are averaged, so
that their sensor noise does not become a fixed error of the plate.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import VideoOpenError
from .sources import open_source

__all__ = ["IMAGE_SUFFIXES", "read_background"]

#: Files read as one photograph (anything else is opened as a video, folder or glob).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


def read_background(spec, image_size_wh: tuple[int, int] | None = None, max_frames: int = 1000) -> np.ndarray:
    """The background plate (H, W) float32, greyscale (full-range luma, as the frames).

    ``spec``: one image file, or a video, image folder or glob whose decodable frames (at
    most ``max_frames``) are averaged. ``image_size_wh``: the frames' size, which the plate
    must have.

    Raises
    ------
    VideoOpenError
        The file cannot be read, holds no decodable frame, its frames differ in size, or
        its size is not ``image_size_wh``.
    """
    text = str(spec)
    path = Path(text)
    if not path.exists() and not any(c in text for c in "*?["):
        raise VideoOpenError(f"{text}: no such file or folder for the background plate")
    if path.suffix.lower() in IMAGE_SUFFIXES and path.is_file():
        img = cv2.imread(text, cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise VideoOpenError(f"{text}: the background plate could not be read as an image")
        plate, n = img.astype(np.float64), 1
    else:
        plate, n = None, 0
        with open_source(text, fps=None if path.is_file() else 1.0) as src:
            for frame in src:
                if frame.image is None:
                    continue
                if plate is None:
                    plate = np.zeros(frame.image.shape, np.float64)
                elif frame.image.shape != plate.shape:
                    raise VideoOpenError(f"{text}: frame {frame.index} of the background is "
                                         f"{frame.image.shape[1]}x{frame.image.shape[0]} px, the first "
                                         f"{plate.shape[1]}x{plate.shape[0]} px")
                plate += frame.image
                n += 1
                if n >= max_frames:
                    break
        if plate is None:
            raise VideoOpenError(f"{text}: the background has no decodable frame")
    plate /= n
    if image_size_wh is not None and (plate.shape[1], plate.shape[0]) != tuple(image_size_wh):
        raise VideoOpenError(f"{text}: the background plate is {plate.shape[1]}x{plate.shape[0]} px but the camera's "
                             f"frames are {image_size_wh[0]}x{image_size_wh[1]} px")
    return plate.astype(np.float32)
