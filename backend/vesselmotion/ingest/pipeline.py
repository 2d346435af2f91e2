"""The measuring pipeline: frames -> tracked poses -> the vessel's six motions.

This strings the pure layers together and is what both the CLI and the workers run:
``measure_frames`` turns a stream of frames into per-frame pose records (lazily, so a long
recording or a live stream never has to fit in memory), and ``series_from_records`` turns
records into a :class:`MotionSeries` relative to the chosen reference.
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import TrackingError
from ..formats.seed import Seed
from ..motion.poses import Reference, motions_from_poses
from ..motion.series import MotionSeries
from ..targets import Vessel
from ..vision.camera import CameraModel
from ..vision.detect_cuboid import DetectConfig, detect_vessel
from ..vision.detect_markers import detect_markers
from ..vision.target_health import HealthEvent
from ..vision.tracker import STATUS_TARGETS_DISAGREE, TrackerConfig, VesselTracker

__all__ = ["FrameRecord", "measure_frames", "measure_source", "series_from_records", "prefetched", "STATUS_BEFORE_SEED",
           "mark_before_health_events", "health_hold"]

#: Status of frames that precede the seed frame: tracking starts at the seed.
STATUS_BEFORE_SEED = "before_seed"


@dataclass(frozen=True)
class FrameRecord:
    """The measurement of one frame.

    Attributes
    ----------
    index : int
        Frame index in the source.
    t_s : float
        Time, seconds.
    status : str
        "ok", "lost", "decode_error", "before_seed", ...
    T_cam_from_vessel : ndarray (4, 4) or None
    rms_px : float
        Reprojection RMS (NaN without a pose).
    n_points : int
        Points the pose used.
    target_rms_px : dict of str -> float
        Per-target reprojection RMS.
    target_states : dict of str -> str
        Each target's health (``ok``, ``learning``, ``loose``, ``disagree``, ...; see
        :mod:`vesselmotion.vision.target_health`); empty without a pose.
    health_event : HealthEvent or None
        A target found out of place in this frame.
    """

    index: int
    t_s: float
    status: str
    T_cam_from_vessel: np.ndarray | None
    rms_px: float
    n_points: int
    target_rms_px: dict = field(default_factory=dict)
    target_states: dict = field(default_factory=dict)
    health_event: HealthEvent | None = None


def measure_frames(frames: Iterable, camera: CameraModel, vessel: Vessel, seed: Seed | None,
                   config: TrackerConfig | None = None,
                   detect: DetectConfig | None = None, background: np.ndarray | None = None) -> Iterator[FrameRecord]:
    """Track the vessel through ``frames`` (objects with index, t_s, image, status).

    With a seed the tracker starts at ``seed.frame`` (earlier frames are reported
    ``before_seed``). Without one, the targets are found unaided in the first decodable
    frame, which then serves as the seed: the vessel's ArUco markers when it has any
    (:func:`~vesselmotion.vision.detect_markers.detect_markers`), else its cuboids
    (:func:`~vesselmotion.vision.detect_cuboid.detect_vessel`, configured by ``detect``).
    ``background``, optional: a still scene's background plate
    (:func:`~vesselmotion.ingest.background.read_background`), for the tracker.

    Raises
    ------
    TrackingError
        The seed frame is missing or undecodable, its targets cannot be measured, or the
        unaided detection cannot find or unambiguously label the targets.
    """
    tracker = VesselTracker(camera, vessel, config, background)
    started = False
    for fr in frames:
        if seed is not None and fr.index < seed.frame:
            yield FrameRecord(fr.index, fr.t_s, STATUS_BEFORE_SEED, None, float("nan"), 0)
            continue
        if not started:
            if seed is None and fr.image is None:
                yield FrameRecord(fr.index, fr.t_s, fr.status, None, float("nan"), 0)
                continue
            if seed is not None and (fr.index != seed.frame or fr.image is None):
                raise TrackingError(
                    f"the seed is for frame {seed.frame} but that frame is "
                    f"{'undecodable' if fr.index == seed.frame else 'not in the selected range'}"
                )
            _check_size(fr.image, camera)
            targets = seed.targets if seed is not None else _detect(fr.image, camera, vessel, detect)
            m = tracker.initialise(fr.image, targets)
            started = True
        elif fr.image is None:
            tracker.skip()
            yield FrameRecord(fr.index, fr.t_s, fr.status, None, float("nan"), 0)
            continue
        else:
            m = tracker.track(fr.image)
        yield FrameRecord(fr.index, fr.t_s, m.status, m.T_cam_from_vessel, m.rms_px, m.n_points, m.target_rms_px,
                          m.target_states, m.health_event)
    if not started:
        raise TrackingError("the source ended before the seed frame" if seed is not None
                            else "the source has no decodable frame to find the targets in")


def _detect(image: np.ndarray, camera: CameraModel, vessel: Vessel, detect: DetectConfig | None) -> dict:
    """Unaided seed: the vessel's markers when it has any (they name themselves), else its cubes."""
    if any(t.kind == "aruco" for t in vessel.targets):
        return detect_markers(image, camera, vessel).targets
    return detect_vessel(image, camera, vessel, detect or DetectConfig()).targets


#: Frames marked before the estimated start of a target's move (its uncertainty).
ONSET_MARGIN_FRAMES = 2


def health_hold(config: TrackerConfig | None) -> int:
    """How many records :func:`mark_before_health_events` holds back for ``config``."""
    return (config or TrackerConfig()).health.window_frames + 10


def mark_before_health_events(records: Iterable[FrameRecord], hold: int) -> Iterator[FrameRecord]:
    """Pass records on ``hold`` records late, so that a target-health event can reach back.

    Target health raises its event some frames after a target moved (the change must build
    up in its window first); the event says where the change most likely began
    (``HealthEvent.began_updates_ago``, in measured frames). Frames from there up to the
    event still carry the move, so a recording marks them ``targets_disagree`` too (no
    measurement rather than a wrong one). Only frames still held are marked: live streams,
    which publish every frame at once, do not use this.
    """
    held: deque[FrameRecord] = deque()
    for rec in records:
        ev = rec.health_event
        if ev is not None and ev.began_updates_ago > 0:
            # The change point is uncertain by a frame or two: mark a little earlier.
            left = ev.began_updates_ago + ONSET_MARGIN_FRAMES
            for k in range(len(held) - 1, -1, -1):
                if left <= 0:
                    break
                old = held[k]
                if not old.target_states:  # a frame the health monitor did not see
                    continue
                left -= 1
                if old.status == "ok":
                    held[k] = replace(old, status=STATUS_TARGETS_DISAGREE, T_cam_from_vessel=None)
        held.append(rec)
        while len(held) > hold:
            yield held.popleft()
    yield from held


def measure_source(source: Iterable, camera: CameraModel, vessel: Vessel, seed: Seed | None,
                   config: TrackerConfig | None = None,
                   on_record: Callable[[FrameRecord, int], None] | None = None,
                   detect: DetectConfig | None = None, background: np.ndarray | None = None) -> list[FrameRecord]:
    """Measure a whole frame source, decoding in a background thread.

    ``on_record(record, n_done)`` is called after each frame (progress reporting). Frames
    that carried a target's move before target health raised its event are marked
    (:func:`mark_before_health_events`).
    """
    records: list[FrameRecord] = []
    measured = measure_frames(prefetched(source), camera, vessel, seed, config, detect, background)
    for rec in mark_before_health_events(measured, health_hold(config)):
        records.append(rec)
        if on_record is not None:
            on_record(rec, len(records))
    return records


def _check_size(image: np.ndarray, camera: CameraModel) -> None:
    h, w = image.shape[:2]
    if (w, h) != camera.image_size_wh:
        raise TrackingError(
            f"frames are {w}x{h} but the camera was calibrated for "
            f"{camera.image_size_wh[0]}x{camera.image_size_wh[1]}: use the calibration of this camera and resolution"
        )


def series_from_records(records: list[FrameRecord], reference: Reference | np.ndarray | None = None,
                        meta: dict | None = None) -> MotionSeries:
    """Six motions of the CoG relative to ``reference``: a :class:`Reference` (default: the
    first measured frame) or a fixed reference pose ``T_c_v(t0)`` (4, 4), as the parallel
    jobs and live streams use so that every part of a source shares one zero."""
    n = len(records)
    T = np.full((n, 4, 4), np.nan)
    for i, r in enumerate(records):
        if r.T_cam_from_vessel is not None and r.status == "ok":
            T[i] = r.T_cam_from_vessel
    t = np.array([r.t_s for r in records], dtype=float)
    fixed = reference is not None and not isinstance(reference, Reference)
    if n and (fixed or np.isfinite(T[:, 0, 0]).any()):
        ref = np.asarray(reference, dtype=float) if fixed else (reference or Reference("first"))
        motions = motions_from_poses(T, ref, t_s=t)
    else:
        motions = np.full((n, 6), np.nan)
    return MotionSeries(
        t_s=t,
        frame=np.array([r.index for r in records], dtype=np.int64),
        motions=motions,
        rms_px=np.array([r.rms_px if r.status == "ok" else np.nan for r in records], dtype=float),
        n_points=np.array([r.n_points if r.status == "ok" else 0 for r in records], dtype=np.int64),
        status=tuple(r.status for r in records),
        meta=dict(meta or {}),
    )


def prefetched(iterable: Iterable, maxsize: int = 16,
               on_item: Callable[[object], None] | None = None) -> Iterator:
    """Iterate ``iterable`` in a background thread through a bounded queue.

    Decoding (which releases the GIL inside FFmpeg) then overlaps with measuring. An
    exception in the producer is re-raised in the consumer. ``on_item`` is called in the
    producer thread for each item (e.g. to count decoded frames).
    """
    q: queue.Queue = queue.Queue(maxsize=maxsize)
    done = object()
    stop = threading.Event()

    def produce() -> None:
        try:
            for item in iterable:
                if stop.is_set():
                    return
                if on_item is not None:
                    on_item(item)
                q.put(item)
            q.put(done)
        except BaseException as err:  # handed over to the consumer
            q.put(_Failure(err))

    th = threading.Thread(target=produce, name="vm-prefetch", daemon=True)
    th.start()
    try:
        while True:
            item = q.get()
            if item is done:
                return
            if isinstance(item, _Failure):
                raise item.error
            yield item
    finally:
        stop.set()
        while th.is_alive():
            try:
                q.get_nowait()
            except queue.Empty:
                th.join(0.05)


@dataclass(frozen=True)
class _Failure:
    error: BaseException
