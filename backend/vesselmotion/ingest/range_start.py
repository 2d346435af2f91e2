"""How a range of a recording starts from a pose it can trust (see :mod:`.ranges` for the cut).

A processing job splits a video into consecutive ranges that workers measure in parallel.
Three things keep the ranges consistent with one another and with ``vesselmotion process``:

1. **One reference pose.** Before any range runs, :func:`find_reference` measures the
   reference frame exactly as the CLI does (the seed's frame, initialised from the seed; or,
   without a seed, the first decodable frame, found unaided). Every range computes its
   motions against that one stored pose (:func:`series_against_pose`), so the zero of the
   motions never depends on where a range starts.
2. **The range holding the reference frame** (and every range before it) runs the CLI's
   own :func:`~vesselmotion.ingest.pipeline.measure_frames` from its first frame: its rows
   are those of the CLI, to the last bit.
3. **A later range** starts from a pose found in its own first decodable frame, in this
   order (:func:`measure_range`):

   a. unaided detection of the cuboid targets searched around the reference pose, with the
      camera's viewing side taken from that pose (:func:`viewing_side_from_pose`): the
      vessel moves by centimetres, so the side resolves the labelling that identical cubes
      leave open;
   b. an overlap: start ``overlap_frames`` earlier (from the reference frame itself when it
      is that close, else by detection there) and track up to the range, rows before the
      range being dropped;
   c. the reference pose itself as the tracker's prediction (targets that detection cannot
      find, e.g. a superstructure without cubes, provided the vessel moved less than the
      tracker's acquisition radius since the reference);
   d. otherwise :class:`~vesselmotion.errors.TrackingError`: nothing is guessed.

Limit: the tracker's sub-pixel edge search depends on the pose it predicts from, so a range
started afresh agrees with continuous tracking within the engine's measurement noise, not
bit for bit (measured on the synthetic 960x540 clip: a median difference of 0.03 mm, at most
1.2 mm and 0.13 deg, where the error of either against the truth is 1-3 mm RMS); a range
that starts like the CLI (the first one) agrees bit for bit.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import TrackingError
from ..formats.seed import Seed
from ..motion.series import MotionSeries
from ..targets import Vessel
from ..vision.camera import CameraModel
from ..vision.detect_cuboid import DetectConfig, detect_vessel
from ..vision.tracker import TrackerConfig
from .frames import Frame
from .pipeline import STATUS_BEFORE_SEED, FrameRecord, measure_frames, series_from_records

__all__ = ["ReferencePose", "find_reference", "RangeContext", "FrameOpener", "measure_range",
           "viewing_side_from_pose", "targets_from_pose", "series_against_pose"]

#: ``open_frames(first, end)``: the frames with ``first <= index < end`` (end None: to the
#: end of the source), in order.
FrameOpener = Callable[[int, int | None], Iterator[Frame]]

# A camera this close to a vessel axis (as a share of its distance) is not clearly on
# either side of it: that word is left out of the viewing side.
_SIDE_MIN_SHARE = 0.25


@dataclass(frozen=True)
class ReferencePose:
    """The pose every range's motions are measured from (the earth axes of the job).

    Attributes
    ----------
    frame : int
        The frame it was measured in.
    T_cam_from_vessel : ndarray (4, 4)
        Metres.
    """

    frame: int
    T_cam_from_vessel: np.ndarray

    def __post_init__(self) -> None:
        T = np.array(self.T_cam_from_vessel, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"T_cam_from_vessel must be a finite (4, 4) array, got shape {T.shape}")
        if self.frame < 0:
            raise ValueError(f"frame must be >= 0, got {self.frame}")
        T.setflags(write=False)
        object.__setattr__(self, "T_cam_from_vessel", T)
        object.__setattr__(self, "frame", int(self.frame))

    def to_dict(self) -> dict:
        """JSON form: ``{"frame": int, "T_cam_from_vessel": 4x4 nested list}``."""
        return {"frame": self.frame, "T_cam_from_vessel": self.T_cam_from_vessel.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> ReferencePose:
        """Inverse of :meth:`to_dict` (a float64 round trip through JSON is exact)."""
        return cls(int(d["frame"]), np.array(d["T_cam_from_vessel"], dtype=float))


def find_reference(frames: Iterable[Frame], camera: CameraModel, vessel: Vessel,
                   seed: Seed | None, tracker: TrackerConfig | None = None,
                   detect: DetectConfig | None = None) -> ReferencePose:
    """The first pose the CLI would measure (its "first" reference), from the same code.

    Raises
    ------
    TrackingError
        As :func:`~vesselmotion.ingest.pipeline.measure_frames` (seed frame missing or
        unmeasurable, targets not found unaided).
    """
    for record in measure_frames(frames, camera, vessel, seed, tracker, detect):
        if record.T_cam_from_vessel is not None:
            return ReferencePose(record.index, record.T_cam_from_vessel)
    raise TrackingError("no frame could be measured to serve as the reference")


def viewing_side_from_pose(T_cam_from_vessel) -> tuple[str, ...]:
    """Where the camera stands relative to the vessel under this pose, in LabellingConfig words.

    The camera centre in vessel axes is ``-R.T @ t``; a side is named only when the centre
    lies clearly off that axis (by at least a quarter of its distance from the origin), so
    that centimetres of motion cannot flip it.
    """
    T = np.asarray(T_cam_from_vessel, dtype=float)
    eye = -T[:3, :3].T @ T[:3, 3]
    margin = _SIDE_MIN_SHARE * float(np.linalg.norm(eye))
    words = []
    if abs(eye[1]) >= margin > 0:
        words.append("port" if eye[1] > 0 else "starboard")
    if abs(eye[0]) >= margin > 0:
        words.append("bow" if eye[0] > 0 else "stern")
    return tuple(words)


def targets_from_pose(camera: CameraModel, vessel: Vessel, T_cam_from_vessel) -> dict:
    """Every target point projected with a pose: a tracker seed ``{target: {point: xy_px}}``."""
    T = np.asarray(T_cam_from_vessel, dtype=float)
    out = {}
    for target in vessel.targets:
        names = list(target.points_m)
        xy = camera.project_pose(np.array([target.points_m[n] for n in names]), T[:3, :3], T[:3, 3])
        out[target.name] = dict(zip(names, xy))
    return out


@dataclass(frozen=True)
class RangeContext:
    """Everything a range needs besides its frames.

    ``seed`` is the job's seed (None: found unaided); ``overlap_frames`` how far before a
    range the overlap start (b) begins.
    """

    camera: CameraModel
    vessel: Vessel
    seed: Seed | None
    reference: ReferencePose
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    detect: DetectConfig = field(default_factory=DetectConfig)
    overlap_frames: int = 25

    def __post_init__(self) -> None:
        if self.overlap_frames < 1:
            raise ValueError(f"overlap_frames must be >= 1, got {self.overlap_frames}")

    def measure(self, frames: Iterable[Frame], seed: Seed | None) -> Iterator[FrameRecord]:
        """The CLI's measuring loop over ``frames`` from ``seed``."""
        return measure_frames(frames, self.camera, self.vessel, seed, self.tracker, self.detect)


def measure_range(ctx: RangeContext, open_frames: FrameOpener, start: int,
                  end: int | None) -> Iterator[FrameRecord]:
    """Records of frames ``[start, end)`` (``end`` None: to the end), one per frame, in order.

    See the module docstring for how the range starts.

    Raises
    ------
    TrackingError
        The range holds the reference frame and the CLI's start fails there, or no way of
        starting a later range works (the message lists why each failed).
    """
    ref = ctx.reference.frame
    if end is not None and end <= ref:
        return _before_reference(ctx, open_frames(start, end))
    if start <= ref:
        return ctx.measure(open_frames(start, end), ctx.seed)
    return _restarted(ctx, open_frames, start, end)


def _before_reference(ctx: RangeContext, frames: Iterable[Frame]) -> Iterator[FrameRecord]:
    # As the CLI: "before_seed" with a seed; without one every frame before the reference
    # (the first decodable frame) is undecodable and keeps its decode status.
    for fr in frames:
        status = STATUS_BEFORE_SEED if ctx.seed is not None or fr.image is not None else fr.status
        yield FrameRecord(fr.index, fr.t_s, status, None, float("nan"), 0)


def _restarted(ctx: RangeContext, open_frames: FrameOpener, start: int,
               end: int | None) -> Iterator[FrameRecord]:
    reasons = []
    for label, attempt in _start_attempts(ctx, open_frames, start, end):
        try:
            records = attempt()
        except TrackingError as err:
            reasons.append(f"{label}: {err}")
            continue
        return (r for r in records if r.index >= start)
    raise TrackingError(f"the range from frame {start} could not be started: " + "; ".join(reasons)
                        + ". Process the recording as one range, or give a seed near this frame")


def _start_attempts(ctx: RangeContext, open_frames: FrameOpener, start: int, end: int | None):
    """(label, attempt) in the module docstring's order; each attempt returns records or raises."""
    detect = _side_resolved(ctx.detect, ctx.reference)
    early = start - ctx.overlap_frames

    def detected(first: int) -> Iterator[FrameRecord]:
        return _started(ctx, open_frames(first, end), lambda image: detect_vessel(
            image, ctx.camera, ctx.vessel, detect,
            predicted_T_cam_from_vessel=ctx.reference.T_cam_from_vessel).targets)

    def predicted() -> Iterator[FrameRecord]:
        targets = targets_from_pose(ctx.camera, ctx.vessel, ctx.reference.T_cam_from_vessel)
        return _started(ctx, open_frames(start, end), lambda _image: targets)

    yield f"detection at frame {start}", lambda: detected(start)
    if early <= ctx.reference.frame:
        yield (f"overlap from the reference frame {ctx.reference.frame}",
               lambda: _primed(ctx.measure(open_frames(ctx.reference.frame, end), ctx.seed)))
    else:
        yield f"overlap by detection at frame {early}", lambda: detected(early)
    yield "the reference pose as prediction", predicted


def _side_resolved(detect: DetectConfig, reference: ReferencePose) -> DetectConfig:
    """``detect`` with the viewing side of the reference pose unless one was given."""
    if detect.labelling.viewing_side:
        return detect
    side = viewing_side_from_pose(reference.T_cam_from_vessel)
    return replace(detect, labelling=replace(detect.labelling, viewing_side=side))


def _started(ctx: RangeContext, frames: Iterator[Frame], find_targets) -> Iterator[FrameRecord]:
    """Track from the first decodable frame of ``frames``, seeded by ``find_targets(image)``.

    The start (finding the targets, initialising the tracker) happens before this returns,
    so a failure raises here, before any record is handed out. Frames that do not decode
    keep their status; a range with no decodable frame at all is only such records.
    """
    skipped = []
    try:
        for fr in frames:
            if fr.image is not None:
                seed = Seed(fr.index, find_targets(fr.image))
                return _primed(ctx.measure(itertools.chain([fr], frames), seed), skipped)
            skipped.append(FrameRecord(fr.index, fr.t_s, fr.status, None, float("nan"), 0))
    except BaseException:
        _close(frames)
        raise
    return iter(skipped)


def _primed(records: Iterator[FrameRecord], head: Sequence[FrameRecord] = ()) -> Iterator[FrameRecord]:
    """Run ``records`` up to its first pose now (so its start can fail here), then go on."""
    taken = list(head)
    try:
        for record in records:
            taken.append(record)
            if record.T_cam_from_vessel is not None:
                break
    except BaseException:
        _close(records)
        raise
    return itertools.chain(taken, records)


def _close(iterator: Iterator) -> None:
    """Close a generator (its decoder thread and file) that will not be read any further."""
    close = getattr(iterator, "close", None)
    if close is not None:
        close()


def series_against_pose(records: Sequence[FrameRecord], T_reference,
                        meta: dict | None = None) -> MotionSeries:
    """Six motions of ``records`` relative to a fixed reference pose (4, 4).

    The same columns as :func:`~vesselmotion.ingest.pipeline.series_from_records`
    (rms_px NaN and n_points 0 where the frame is not "ok").
    """
    return series_from_records(list(records), np.asarray(T_reference, dtype=float), meta)
