"""Decode-only frame rate of a video through VideoFileSource, with OpenCV for comparison.

Usage::

    python benchmarks/decode_rate.py [VIDEO] [--repeat N] [--keep CLIP.mp4]

Without VIDEO a 1080p H.264 test clip is made first (300 frames, 25 fps, a moving
checkerboard with camera-like noise, crf 18). Every line is frames/s of greyscale output,
best of ``--repeat`` rounds; nothing is done with the frames.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import av
import cv2
import numpy as np

from vesselmotion.ingest.sources import VideoFileSource

CLIP_SIZE_WH = (1920, 1080)
CLIP_FRAMES = 300
CLIP_NOISE_SIGMA = 1.5   # grey levels: sensor noise left after a camera's own filtering
SQUARE_PX = 80


def make_test_clip(path: Path, n_frames: int = CLIP_FRAMES) -> Path:
    """Write a 1080p H.264 clip (crf 18) of a checkerboard moving 4 px/frame, with noise."""
    w, h = CLIP_SIZE_WH
    margin = 2 * SQUARE_PX
    y, x = np.mgrid[0 : h + margin, 0 : w + margin]
    board = (((x // SQUARE_PX) + (y // SQUARE_PX)) % 2 * 150 + 50).astype(np.int16)
    rng = np.random.default_rng(0)
    noise_bank = rng.normal(0, CLIP_NOISE_SIGMA, (8, h, w)).round().astype(np.int16)
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=25, options={"crf": "18", "preset": "veryfast"})
        stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
        stream.codec_context.thread_type = "AUTO"
        for i in range(n_frames):
            dx, dy = (4 * i) % margin, (2 * i) % margin
            grey = np.clip(board[dy : dy + h, dx : dx + w] + noise_bank[i % 8], 0, 255)
            frame = av.VideoFrame.from_ndarray(grey.astype(np.uint8), format="gray")
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return path


def _source_frames(path: Path, threads: bool) -> Iterator[object]:
    with VideoFileSource(path, threads=threads) as source:
        yield from source


def _pyav_frames(path: Path, to_gray: bool) -> Iterator[object]:
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        stream.codec_context.thread_type = "AUTO"
        for frame in container.decode(stream):
            yield frame.to_ndarray(format="gray") if to_gray else frame


def _opencv_frames(path: Path) -> Iterator[object]:
    capture = cv2.VideoCapture(str(path))
    try:
        while True:
            ok, bgr = capture.read()
            if not ok:
                return
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    finally:
        capture.release()


def best_rates(
    methods: dict[str, Callable[[], Iterator[object]]], repeat: int
) -> dict[str, tuple[float, int]]:
    """Best frames/s of each method over ``repeat`` rounds, and the frames in a pass.

    Rounds go through every method in turn, so a change in machine load hits all alike.
    """
    best: dict[str, tuple[float, int]] = {name: (0.0, 0) for name in methods}
    for _ in range(repeat):
        for name, frames in methods.items():
            t0 = time.perf_counter()
            count = sum(1 for _ in frames())
            rate = count / (time.perf_counter() - t0)
            best[name] = (max(best[name][0], rate), count)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", nargs="?", type=Path, help="video file (default: make one)")
    parser.add_argument("--repeat", type=int, default=3, help="passes per method (best kept)")
    parser.add_argument("--keep", type=Path, help="where to keep the generated clip")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        video = args.video
        if video is None:
            video = args.keep or Path(tmp) / "decode_rate_1080p.mp4"
            t0 = time.perf_counter()
            make_test_clip(video)
            print(f"made {video} in {time.perf_counter() - t0:.1f} s")
        info = VideoFileSource(video).info
        mbit_s = video.stat().st_size * 8 / 1e6 / max(info.duration_s, 1e-9)
        print(f"{video.name}: {info.width}x{info.height} {info.codec}, {info.fps_nominal:g} fps, "
              f"{info.n_frames_estimate} frames, {mbit_s:.1f} Mbit/s")
        methods = {
            "VideoFileSource (threads)": lambda: _source_frames(video, threads=True),
            "VideoFileSource (1 thread)": lambda: _source_frames(video, threads=False),
            "PyAV decode, no conversion": lambda: _pyav_frames(video, to_gray=False),
            "PyAV to_ndarray(gray)": lambda: _pyav_frames(video, to_gray=True),
            "OpenCV VideoCapture + cvtColor": lambda: _opencv_frames(video),
        }
        for name, (rate, count) in best_rates(methods, args.repeat).items():
            print(f"{name:32s} {rate:7.1f} frames/s  ({count} frames)")


if __name__ == "__main__":
    main()
