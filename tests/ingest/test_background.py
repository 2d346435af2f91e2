"""Reading a background plate: one photograph, or frames averaged; bad plates refused by name."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vesselmotion.errors import VideoOpenError
from vesselmotion.ingest.background import read_background


def _frames(folder, n=4, size=(64, 48), seed=0):
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    imgs = [rng.integers(0, 256, (size[1], size[0]), dtype=np.uint8) for _ in range(n)]
    for k, img in enumerate(imgs):
        cv2.imwrite(str(folder / f"img_{k:03d}.png"), img)
    return imgs


def test_frames_are_averaged_and_one_image_is_read_as_it_is(tmp_path):
    imgs = _frames(tmp_path / "plate")
    plate = read_background(tmp_path / "plate", (64, 48))
    assert plate.dtype == np.float32 and plate.shape == (48, 64)
    assert plate == pytest.approx(np.mean(np.array(imgs, float), axis=0), abs=1e-4)
    one = read_background(tmp_path / "plate" / "img_002.png")
    assert np.array_equal(one, imgs[2].astype(np.float32))
    assert read_background(str(tmp_path / "plate" / "img_*.png"), max_frames=2) == pytest.approx(
        (imgs[0].astype(float) + imgs[1]) / 2, abs=1e-4)


def test_a_video_is_averaged(tmp_path):
    from fractions import Fraction

    from vesselmotion.synth.writer import H264Writer

    grey = np.full((48, 64, 3), 120, np.uint8)
    with H264Writer(tmp_path / "plate.mp4", (64, 48), Fraction(10), 0) as video:
        for _ in range(5):
            video.write(grey)
    plate = read_background(tmp_path / "plate.mp4", (64, 48))
    assert plate.shape == (48, 64) and abs(float(plate.mean()) - 120) < 2


def test_a_plate_of_another_size_or_without_a_frame_is_refused_by_name(tmp_path):
    _frames(tmp_path / "plate")
    with pytest.raises(VideoOpenError, match="plate is 64x48 px but the camera's frames are 1920x1080 px"):
        read_background(tmp_path / "plate", (1920, 1080))
    with pytest.raises(VideoOpenError, match="missing.png: no such file or folder for the background plate"):
        read_background(tmp_path / "missing.png")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(VideoOpenError, match="bad.png: the background plate could not be read as an image"):
        read_background(bad)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "x_000.png").write_bytes(b"garbage")
    with pytest.raises(VideoOpenError, match="none of the 1 image files can be read"):
        read_background(empty)
