"""Frame sources: real timestamps, exact indices, selection, damaged files, image folders.

Test videos are written with PyAV into a temporary folder; their truth (frame count, rate,
explicit timestamps, the pixels that went in) is known independently of the code under test.
"""

from __future__ import annotations

import os

from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import av
import cv2
import numpy as np
import pytest

from vesselmotion.errors import VideoOpenError
from vesselmotion.ingest.decode import FrameClock, decoded_slots
from vesselmotion.ingest.sources import (
    Frame,
    FrameSelection,
    ImageSequenceSource,
    VideoFileSource,
    open_source,
    probe_video,
)

W, H = 160, 120


def pattern_rgb(i: int, w: int = W, h: int = H) -> np.ndarray:
    """A checkerboard moving 3 px right and 2 px down per frame, with a colour tint."""
    y, x = np.mgrid[0:h, 0:w]
    board = ((x + 3 * i) % 64 < 32) ^ ((y + 2 * i) % 48 < 24)
    g = (board * 160 + 40).astype(np.int64)
    return np.dstack([g, (g // 2 + i) % 256, 255 - g]).astype(np.uint8)


def write_video(path: Path, n: int, rate, codec: str = "libx264", *, fmt: str | None = None,
                pts_ms: list[int] | None = None, options: dict | None = None,
                bit_rate: int | None = None) -> Path:
    """Encode ``n`` frames of ``pattern_rgb``; explicit millisecond pts when given."""
    with av.open(str(path), "w", format=fmt) as out:
        stream = out.add_stream(codec, rate=rate, options=options or {})
        stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
        if bit_rate:
            stream.bit_rate = bit_rate
        if pts_ms is not None:
            stream.codec_context.time_base = Fraction(1, 1000)
        for i in range(n):
            frame = av.VideoFrame.from_ndarray(pattern_rgb(i), format="rgb24")
            if pts_ms is not None:
                frame.pts, frame.time_base = pts_ms[i], Fraction(1, 1000)
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return path


@pytest.fixture(scope="module")
def videos(tmp_path_factory) -> SimpleNamespace:
    d = tmp_path_factory.mktemp("videos")
    gop = {"g": "10", "bf": "2"}
    return SimpleNamespace(
        h264_25=write_video(d / "h264_25.mp4", 50, 25),
        h264_2997=write_video(d / "h264_2997.mp4", 45, Fraction(30000, 1001)),
        mpeg4_25=write_video(d / "mpeg4_25.avi", 40, 25, "mpeg4"),
        gop_mp4=write_video(d / "gop.mp4", 100, 25, options=gop),
        gop_ts=write_video(d / "gop.ts", 100, 25, fmt="mpegts", options=gop),
        gop_mkv_2997=write_video(d / "gop.mkv", 90, Fraction(30000, 1001), options=gop),
        gop_mpeg4=write_video(d / "gop_mpeg4.avi", 100, 25, "mpeg4", options={"g": "10"}),
        ts_100=write_video(d / "long.ts", 100, 25, fmt="mpegts", options={"g": "25"}),
        mkv_100=write_video(d / "long.mkv", 100, 25),
        dir=d,
    )


VFR_PTS_MS = [0, 40, 80, 150, 160, 300, 310, 320, 500, 540, 580, 600, 700, 740, 780, 820, 900]


def decode_all(source) -> list[Frame]:
    with source:
        return list(source)


# --- constant rate: count, exact indices, t = n / fps ---------------------------------------

@pytest.mark.parametrize("name, n, rate, codec", [
    ("h264_25", 50, Fraction(25), "h264"),
    ("h264_2997", 45, Fraction(30000, 1001), "h264"),
    ("mpeg4_25", 40, Fraction(25), "mpeg4"),
])
def test_constant_rate_indices_and_times(videos, name, n, rate, codec):
    source = VideoFileSource(getattr(videos, name))
    frames = decode_all(source)
    assert [f.index for f in frames] == list(range(n))
    assert all(f.status == "ok" and f.image.shape == (H, W) for f in frames)
    np.testing.assert_allclose([f.t_s for f in frames], [k / float(rate) for k in range(n)],
                               rtol=0, atol=1e-6)
    info = source.info
    assert (info.width, info.height, info.codec) == (W, H, codec)
    assert info.fps_nominal == pytest.approx(float(rate))
    assert info.n_frames_estimate == n
    assert info.duration_s == pytest.approx(n / float(rate), abs=1.5 / float(rate))


def test_single_threaded_decoding_gives_the_same_frames(videos):
    threaded = decode_all(VideoFileSource(videos.gop_mp4))
    single = decode_all(VideoFileSource(videos.gop_mp4, threads=False))
    assert [f.index for f in single] == [f.index for f in threaded] == list(range(100))
    assert all(np.array_equal(a.image, b.image) for a, b in zip(single, threaded))


# --- variable frame rate: times follow the pts ---------------------------------------------

@pytest.mark.parametrize("suffix", ["mkv", "mp4"])
def test_variable_frame_rate_times_follow_pts(tmp_path, suffix):
    path = write_video(tmp_path / f"vfr.{suffix}", len(VFR_PTS_MS), 25, pts_ms=VFR_PTS_MS)
    frames = decode_all(VideoFileSource(path))
    assert [f.index for f in frames] == list(range(len(VFR_PTS_MS)))
    np.testing.assert_allclose([f.t_s for f in frames], np.array(VFR_PTS_MS) / 1000.0,
                               rtol=0, atol=1e-9)
    # a window inside the irregular part: the frames at 0.30, 0.31, 0.32 and 0.50 s
    window = decode_all(VideoFileSource(path, start_s=0.2, end_s=0.54))
    assert [(f.index, round(f.t_s, 6)) for f in window] == [(5, 0.3), (6, 0.31), (7, 0.32),
                                                           (8, 0.5)]


# --- start_s / end_s / step ------------------------------------------------------------------

@pytest.mark.parametrize("name", ["gop_mp4", "gop_ts", "gop_mpeg4"])
@pytest.mark.parametrize("start_s, end_s, step, expected", [
    (0.5, 1.5, 1, list(range(13, 38))),      # 12 * 0.04 = 0.48 < 0.5 <= 0.52 = 13 * 0.04
    (1.0, None, 3, list(range(25, 100, 3))),
    (1.7, 2.3, 2, list(range(43, 58, 2))),
    (None, 0.2, 1, [0, 1, 2, 3, 4]),
    (2.0, 2.04, 1, [50]),
    (9.0, None, 1, []),                       # after the end of the 4 s clip
])
def test_selection_picks_exact_indices_and_times(videos, name, start_s, end_s, step, expected):
    path = getattr(videos, name)
    frames = decode_all(VideoFileSource(path, start_s, end_s, step))
    assert [f.index for f in frames] == expected
    np.testing.assert_allclose([f.t_s for f in frames], np.array(expected) / 25.0, atol=1e-6)
    # frames decoded after a seek are the very pictures decoded from the start
    full = {f.index: f.image for f in decode_all(VideoFileSource(path))}
    assert all(np.array_equal(f.image, full[f.index]) for f in frames)


def test_selection_at_2997_fps_after_seek(videos):
    frames = decode_all(VideoFileSource(videos.gop_mkv_2997, start_s=1.0, end_s=2.0, step=4))
    # k / 29.97 >= 1.0 first at k = 30 (1.001 s); < 2.0 up to k = 59 (1.969 s)
    assert [f.index for f in frames] == list(range(30, 60, 4))
    # Matroska stores milliseconds: times are the rounded timestamps
    np.testing.assert_allclose([f.t_s for f in frames],
                               [round(k * 1001 / 30) / 1000 for k in range(30, 60, 4)], atol=1e-9)


@pytest.mark.parametrize("kwargs, message", [
    ({"step": 0}, "step"),
    ({"step": 1.5}, "step"),
    ({"start_s": -1.0}, "start_s"),
    ({"end_s": float("nan")}, "end_s"),
    ({"start_s": 2.0, "end_s": 1.0}, "after start_s"),
])
def test_selection_rejects_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FrameSelection(**kwargs)


# --- damaged files ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["ts_100", "mkv_100"])
def test_truncated_file_gives_frames_up_to_the_cut_and_ends_cleanly(videos, tmp_path, name):
    data = getattr(videos, name).read_bytes()
    cut = tmp_path / f"cut{getattr(videos, name).suffix}"
    cut.write_bytes(data[: len(data) // 2])
    frames = decode_all(VideoFileSource(cut))
    n = len(frames)
    assert 35 <= n <= 60   # about half of the 100 frames, bitrate being roughly uniform
    assert [f.index for f in frames] == list(range(n))
    np.testing.assert_allclose([f.t_s for f in frames], np.arange(n) / 25.0, atol=1e-6)
    # Only frames still in the decoder at the cut can fail: with frame threads (one per core
    # and one more) a busy machine has up to that many pictures in flight when the damaged
    # packet's error discards what that decode call would have returned.
    in_flight = (os.cpu_count() or 1) + 2
    assert all(f.status == "ok" for f in frames[: n - in_flight])
    clean = decode_all(VideoFileSource(getattr(videos, name)))
    assert all(np.array_equal(f.image, clean[f.index].image) for f in frames if f.image is not None)


def test_corrupted_bytes_give_decode_errors_and_the_run_reaches_the_end(videos, tmp_path):
    data = bytearray(videos.ts_100.read_bytes())
    start = len(data) // 3
    data[start : start + 4000] = np.random.default_rng(0).integers(0, 256, 4000, np.uint8).tobytes()
    damaged = tmp_path / "damaged.ts"
    damaged.write_bytes(bytes(data))
    frames = decode_all(VideoFileSource(damaged))
    # constant rate: the frames lost in the damage still hold their places
    assert [f.index for f in frames] == list(range(100))
    np.testing.assert_allclose([f.t_s for f in frames], np.arange(100) / 25.0, atol=1e-6)
    bad = [f.index for f in frames if f.status == "decode_error"]
    assert bad and all(f.image is None for f in frames if f.status == "decode_error")
    assert frames[-1].status == "ok"
    # from the first keyframe after the damage (GOP of 25) the pictures are intact again
    clean = decode_all(VideoFileSource(videos.ts_100))
    resync = (max(bad) // 25 + 1) * 25
    assert resync < 100
    assert all(np.array_equal(frames[k].image, clean[k].image) for k in range(resync, 100))


# --- files that are not videos ---------------------------------------------------------------

def _write_wav(path: Path) -> Path:
    with av.open(str(path), "w") as out:
        stream = out.add_stream("pcm_s16le", rate=8000)
        frame = av.AudioFrame.from_ndarray(np.zeros((1, 800), np.int16), format="s16",
                                           layout="mono")
        frame.sample_rate = 8000
        for packet in list(stream.encode(frame)) + list(stream.encode()):
            out.mux(packet)
    return path


@pytest.mark.parametrize("make, reason", [
    (lambda d: d / "missing.mp4", "no such file"),
    (lambda d: (d / "notes.txt").write_text("not a video\n") and d / "notes.txt", "Invalid data"),
    (lambda d: (d / "empty.mp4").write_bytes(b"") or d / "empty.mp4", "Invalid data"),
    (lambda d: _write_wav(d / "sound.wav"), "no video stream"),
    (lambda d: d, "is a folder"),
])
def test_unopenable_files_raise_video_open_error_with_reason(tmp_path, make, reason):
    path = make(tmp_path)
    for opener in (probe_video, VideoFileSource):
        with pytest.raises(VideoOpenError, match=reason) as err:
            opener(path)
        assert str(path) in str(err.value)


def test_random_bytes_are_not_a_video(tmp_path):
    path = tmp_path / "noise.mp4"
    path.write_bytes(np.random.default_rng(1).integers(0, 256, 50_000, np.uint8).tobytes())
    with pytest.raises(VideoOpenError, match="Invalid data|no video stream|cannot be decoded"):
        probe_video(path)


def test_a_video_whose_pictures_are_all_destroyed_cannot_be_opened(videos, tmp_path):
    data = bytearray(videos.h264_25.read_bytes())
    with av.open(str(videos.h264_25)) as container:
        spans = [(p.pos, p.pos + p.size) for p in container.demux(video=0) if p.size]
    first, last = spans[0][0], spans[-1][1]
    data[first:last] = bytes(last - first)     # the header (moov) survives, the data does not
    zeroed = tmp_path / "zeroed.mp4"
    zeroed.write_bytes(bytes(data))
    with pytest.raises(VideoOpenError, match="video stream cannot be decoded"):
        probe_video(zeroed)
    with pytest.raises(VideoOpenError, match="video stream cannot be decoded"):
        VideoFileSource(zeroed)


def test_probe_video_describes_a_decodable_file(videos):
    info = probe_video(videos.gop_mkv_2997)
    assert (info.width, info.height, info.codec) == (W, H, "h264")
    assert info.fps_nominal == pytest.approx(30000 / 1001, rel=1e-3)
    assert info.duration_s == pytest.approx(90 * 1001 / 30000, abs=0.05)


# --- greyscale and colour values -------------------------------------------------------------

@pytest.mark.parametrize("codec, options, bit_rate, mean_tol, colour_tol", [
    ("libx264", {"crf": "0"}, None, 0.6, 3),   # lossless in YUV: colour-conversion rounding
    ("mpeg4", {}, 4_000_000, 1.0, 8),          # high rate; 4:2:0 chroma at checker edges
])
def test_grey_is_the_luma_of_the_encoded_frames(tmp_path, codec, options, bit_rate, mean_tol,
                                                colour_tol):
    path = write_video(tmp_path / f"luma_{codec}.mkv", 10, 25, codec, options=options,
                       bit_rate=bit_rate)
    frames = decode_all(VideoFileSource(path, colour=True))
    for f in frames:
        rgb = pattern_rgb(f.index)
        truth = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(float)   # BT.601 luma
        assert np.abs(f.image - truth).mean() < mean_tol
        assert np.percentile(np.abs(f.image - truth), 99) <= 3 * mean_tol + 1
        bgr_truth = rgb[:, :, ::-1].astype(float)   # swapped channels would be ~160 off
        assert np.median(np.abs(f.colour - bgr_truth)) <= colour_tol


# --- image sequences -------------------------------------------------------------------------

@pytest.fixture()
def image_folder(tmp_path) -> Path:
    """img1..img12.png whose grey level is 10 x the number; img7.png is not an image."""
    folder = tmp_path / "images"
    folder.mkdir()
    for k in range(1, 13):
        cv2.imwrite(str(folder / f"img{k}.png"), np.full((24, 32), 10 * k, np.uint8))
    (folder / "img7.png").write_bytes(b"this is not a PNG")
    (folder / "readme.txt").write_text("ignored: not an image suffix")
    return folder


def test_image_folder_natural_order_times_and_decode_error(image_folder):
    source = ImageSequenceSource(image_folder, fps=10.0)
    frames = decode_all(source)
    assert [f.index for f in frames] == list(range(12))
    np.testing.assert_allclose([f.t_s for f in frames], np.arange(12) / 10.0, atol=1e-12)
    grey = [None if f.image is None else int(f.image[0, 0]) for f in frames]
    assert grey == [10, 20, 30, 40, 50, 60, None, 80, 90, 100, 110, 120]   # img2 before img10
    assert frames[6].status == "decode_error"
    assert Path(source.files[9]).name == "img10.png"
    info = source.info
    assert (info.width, info.height, info.fps_nominal, info.n_frames_estimate) == (32, 24, 10.0, 12)
    assert info.duration_s == pytest.approx(1.2)


def test_image_glob_with_selection_and_colour(image_folder):
    source = open_source(str(image_folder / "img1*.png"), fps=4.0, start_s=0.2, step=2,
                         colour=True)
    frames = decode_all(source)
    # matches img1, img10, img11, img12 -> t = 0, .25, .5, .75; from 0.25 s every 2nd
    assert [(f.index, f.t_s) for f in frames] == [(1, 0.25), (3, 0.75)]
    assert [int(f.image[0, 0]) for f in frames] == [100, 120]
    assert frames[0].colour.shape == (24, 32, 3)


@pytest.mark.parametrize("fps", [None, 0, -5.0, float("inf")])
def test_image_sequence_needs_a_positive_fps(image_folder, fps):
    with pytest.raises(VideoOpenError, match="fps > 0"):
        ImageSequenceSource(image_folder, fps=fps)


def test_empty_or_missing_image_sources_are_clear_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(VideoOpenError, match="no image files"):
        ImageSequenceSource(tmp_path / "empty", fps=25)
    with pytest.raises(VideoOpenError, match="no files match"):
        open_source(str(tmp_path / "nothing_*.png"), fps=25)
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "a.png").write_bytes(b"junk")
    with pytest.raises(VideoOpenError, match="none of the 1 image files"):
        ImageSequenceSource(tmp_path / "broken", fps=25)


# --- open_source dispatch --------------------------------------------------------------------

def test_open_source_picks_the_right_source(videos, image_folder):
    with open_source(videos.h264_25) as video:
        assert isinstance(video, VideoFileSource)
    assert isinstance(open_source(image_folder, fps=25), ImageSequenceSource)
    with pytest.raises(VideoOpenError, match="files, image folders and glob patterns"):
        open_source("rtsp://127.0.0.1:8554/cam")
    with pytest.raises(VideoOpenError, match="fps is for image sequences"):
        open_source(videos.h264_25, fps=25)
    with pytest.raises(VideoOpenError, match="fps > 0"):
        open_source(image_folder)


def test_source_can_be_iterated_twice_and_closed_mid_way(videos):
    source = VideoFileSource(videos.h264_25, step=10)
    assert [f.index for f in source] == [0, 10, 20, 30, 40]
    frames = iter(source)
    assert next(frames).index == 0
    source.close()
    assert list(frames) == []   # the closed decoder ends the iteration
    assert [f.index for f in source] == [0, 10, 20, 30, 40]


# --- the frame clock and slot matching, without FFmpeg ---------------------------------------

def test_frame_clock_fills_lost_frames_of_a_constant_rate_stream():
    clock = FrameClock(Fraction(1, 90000), 7200, Fraction(25), first_index=0)
    # 25 fps = 3600 ticks; the frames at 3 and 4 never arrived
    placed = [entry for pts in (7200, 10800, 14400, 25200) for entry in clock.place(pts)]
    assert placed == [(0, 0.0, False), (1, 0.04, False), (2, 0.08, False),
                      (3, 0.12, True), (4, 0.16, True), (5, 0.2, False)]
    assert clock.constant_rate


def test_frame_clock_counts_frames_of_a_variable_rate_stream():
    clock = FrameClock(Fraction(1, 1000), 0, Fraction(25), first_index=0)
    placed = [entry for pts in (0, 40, 150, 160, 400) for entry in clock.place(pts)]
    assert placed == [(0, 0.0, False), (1, 0.04, False), (2, 0.15, False), (3, 0.16, False),
                      (4, 0.4, False)]
    assert not clock.constant_rate


def test_frame_clock_after_a_seek_and_after_a_discontinuity():
    clock = FrameClock(Fraction(1, 30000), 0, Fraction(30000, 1001), first_index=None)
    assert clock.place(1001 * 300) == [(300, 10.01, False)]   # index from the timestamp
    # a jump of 2 hours is a discontinuity, not 216 000 lost frames
    assert clock.place(30000 * 7200) == [(301, 7200.0, False)]
    assert clock.place(None) == [(302, pytest.approx(302 * 1001 / 30000), False)]


def test_decoded_slots_reports_packets_that_never_decode():
    class Codec:
        def decode(self, packet):
            if packet is None or packet.pts in (1, 4):   # 1 fails, 4 is delayed
                return []
            if packet.pts == 5:
                return [SimpleNamespace(pts=4, best_effort_timestamp=4)]
            return [SimpleNamespace(pts=packet.pts, best_effort_timestamp=packet.pts)]

    packets = [SimpleNamespace(pts=p, is_discard=False) for p in (0, 1, 2, 3, 4, 5)]
    slots = [(pts, frame is not None) for pts, frame in decoded_slots(packets, Codec())]
    # picture 4 leaves the decoder with packet 5, whose own picture never comes
    assert slots == [(0, True), (1, False), (2, True), (3, True), (4, True), (5, False)]


def test_decoded_slots_of_no_packets_is_empty():
    silent = SimpleNamespace(decode=lambda packet: [])
    assert list(decoded_slots([], silent)) == []


def test_frame_validates_itself():
    image = np.zeros((4, 5), np.uint8)
    assert Frame(0, 0.0, image).status == "ok"
    with pytest.raises(ValueError, match="ok frame needs image"):
        Frame(0, 0.0, None, "ok")
    with pytest.raises(ValueError, match="carries no image"):
        Frame(0, 0.0, image, "decode_error")
    with pytest.raises(ValueError, match="status must be"):
        Frame(0, 0.0, None, "lost")
    with pytest.raises(ValueError, match="colour must have shape"):
        Frame(0, 0.0, image, "ok", np.zeros((4, 4, 3), np.uint8))
