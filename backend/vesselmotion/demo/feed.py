"""The demo camera: the demo clip played as a live MJPEG camera.

Like a real camera, every viewer sees the same picture at the same instant: the frame shown
at wall-clock time ``t`` is ``floor(t * fps) mod n_frames`` of the clip, whoever asks. (So
the stream manager's connection and a dashboard snapshot taken at the same time show the
same picture.) The clip is decoded once and kept as JPEG parts in memory (the 960x540
demo clip of 150 frames is about 10 MB).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import AsyncIterator
from pathlib import Path

import cv2

from ..ingest.sources import open_source

__all__ = ["DemoCamera", "demo_camera", "clip_folder", "BOUNDARY"]

BOUNDARY = "vmdemoframe"
_JPEG_QUALITY = 90
_cache: dict[tuple[str, float], DemoCamera] = {}
_lock = threading.Lock()


def clip_folder(data_dir: Path) -> Path:
    """Where the demo clip is cached (``render_clip``'s files: video.mp4, camera.json...)."""
    return Path(data_dir) / "demo" / "clip"


class DemoCamera:
    """A clip's frames as multipart JPEG parts, played at ``fps`` on the wall clock.

    Parameters
    ----------
    video : Path
        The clip.
    fps : float
        Frames per second it is played at.
    """

    boundary = BOUNDARY

    def __init__(self, video: Path, fps: float) -> None:
        self.fps = float(fps)
        parts = []
        with open_source(video) as src:
            for frame in src:
                if frame.image is None:
                    continue
                ok, jpeg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, _JPEG_QUALITY])
                if ok:
                    data = jpeg.tobytes()
                    parts.append(b"--%s\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n"
                                 % (BOUNDARY.encode(), len(data)) + data + b"\r\n")
        if not parts:
            raise ValueError(f"{video}: no frame decodes")
        self._parts = parts

    @property
    def n_frames(self) -> int:
        return len(self._parts)

    def index_at(self, t_s: float) -> int:
        """The clip frame shown at wall-clock time ``t_s`` (POSIX seconds)."""
        return int(t_s * self.fps) % len(self._parts)

    async def parts(self) -> AsyncIterator[bytes]:
        """Multipart parts, one per frame interval, until the client goes away."""
        period_s = 1.0 / self.fps
        tick = int(time.time() * self.fps)
        while True:
            yield self._parts[tick % len(self._parts)]
            tick += 1
            # Sleep to the next tick of the shared clock; a slow client skips frames as a
            # camera's viewer would, instead of falling behind.
            delay_s = tick * period_s - time.time()
            if delay_s > 0:
                await asyncio.sleep(delay_s)
            else:
                tick = int(time.time() * self.fps)


def demo_camera(data_dir: Path, fps: float = 25.0) -> DemoCamera | None:
    """The demo camera of this data dir, None while no demo clip is installed."""
    video = clip_folder(data_dir) / "video.mp4"
    try:
        key = (str(video), video.stat().st_mtime)
    except FileNotFoundError:
        return None
    with _lock:
        if key not in _cache:
            _cache.clear()
            _cache[key] = DemoCamera(video, fps)
        return _cache[key]
