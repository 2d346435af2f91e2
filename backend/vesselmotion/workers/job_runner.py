"""What a worker does with a processing job: lease its ranges one by one and measure them.

:func:`run_job` is the body of the ``vesselmotion.process_job`` task, free of Celery so the
tests can drive it directly. Per call it

1. marks the job running;
2. claims a range with a lease (a pending range, or one whose worker died and whose lease
   expired), renews the lease from a heartbeat thread while it works, measures the range
   (:func:`~vesselmotion.ingest.range_start.measure_range`) and writes its samples in
   batches of ``batch_frames`` rows (idempotent inserts: a range run again after its worker
   died rewrites nothing it had written), updating the job's progress after each batch.
   The job's reference pose is stored by the first worker that has it: the range holding
   the reference frame finds it as its first pose (as the CLI does); a worker starting a
   later range first measures it when it is not stored yet
   (:func:`~vesselmotion.ingest.range_start.find_reference`);
3. marks the range done in the transaction of its last batch, claims the next one, and
   when none is left marks the job done if every range is.

A range whose worker loses its lease stops (another worker has it); a cancelled job's
ranges are given back as pending, so a retry runs them; an error of the engine (a range
that cannot start, an unreadable video) fails the range and the job with its message.
A range re-run from its start gives the same rows as before: the start is deterministic.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterator
from dataclasses import MISSING, asdict, dataclass, fields

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from ..db.repositories import jobs as job_repo
from ..db.repositories.samples import insert_samples, rows_from_series
from ..db.repositories.sources import get_source
from ..db.session import session_scope
from ..errors import TrackingError, VesselMotionError
from ..formats.camera import camera_from_dict
from ..formats.seed import Seed, seed_from_dict
from ..formats.vessel import vessel_from_dict
from ..ingest.pipeline import FrameRecord, health_hold, mark_before_health_events, measure_frames
from ..ingest.range_start import (RangeContext, ReferencePose, find_reference, measure_range,
                                  series_against_pose)
from ..ingest.ranges import video_frames
from ..live.messages import job_message
from ..targets import Vessel
from ..vision.camera import CameraModel
from ..vision.detect_cuboid import DetectConfig
from ..vision.labelling import LabellingConfig
from ..vision.pose import SolverConfig
from ..vision.tracker import TrackerConfig
from .alarms import evaluate_recording_logged

__all__ = ["JobConfig", "RunResult", "run_job", "MAX_ATTEMPTS"]

log = logging.getLogger(__name__)

#: A range started this many times without finishing (its worker died each time: a file
#: that crashes the decoder, memory exhaustion) fails its job instead of killing more.
MAX_ATTEMPTS = 5

Factory = sessionmaker[Session]
#: Receives a job's ``job`` live message after each stored batch.
Progress = Callable[[dict], None]


@dataclass(frozen=True)
class JobConfig:
    """What a job runs with, fixed at its creation (``processing_jobs.config``).

    Attributes
    ----------
    video_path : str
        The recording on the server's disk.
    fps : float
        Its average frame rate, frames/s (frame numbers <-> seek times).
    camera, vessel : dict
        camera.json and vessel.json documents (a snapshot: a later calibration does not
        change a job).
    seed : dict or None
        seed.json document; None: the cuboid targets are found unaided.
    viewing_side : str
        Where the camera stands ("starboard bow"), as ``vesselmotion process --viewing-side``.
    solver : str
        Pose solver, as ``vesselmotion process --solver`` ("posit" runs unrefined).
    batch_frames : int
        Samples written per transaction.
    lease_s : float
        A range's lease; renewed every third of it, taken over this long after its worker died.
    overlap_frames : int
        How far before a range its overlap start begins (see ``ingest.range_start``).
    """

    video_path: str
    fps: float
    camera: dict
    vessel: dict
    seed: dict | None = None
    viewing_side: str = ""
    solver: str = "sqpnp"
    batch_frames: int = 250
    lease_s: float = 30.0
    overlap_frames: int = 25

    def __post_init__(self) -> None:
        if self.batch_frames < 1 or not self.lease_s > 0 or self.overlap_frames < 1:
            raise ValueError(f"need batch_frames >= 1, lease_s > 0, overlap_frames >= 1; got "
                             f"{self.batch_frames}, {self.lease_s}, {self.overlap_frames}")

    def to_dict(self) -> dict:
        """The JSON document stored with the job."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> JobConfig:
        """Inverse of :meth:`to_dict`; unknown keys are refused (a typo must not pass)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown job config keys {unknown}; known: {sorted(known)}")
        missing = sorted(f.name for f in fields(cls) if f.name not in d
                         and f.default is MISSING)
        if missing:
            raise ValueError(f"job config lacks {missing}")
        return cls(**d)

    def engine(self) -> _Engine:
        """The engine's inputs: camera, vessel, seed and the tracker's and detector's settings."""
        vessel = vessel_from_dict(self.vessel, "job vessel")
        return _Engine(
            camera=camera_from_dict(self.camera, "job camera"), vessel=vessel,
            seed=seed_from_dict(self.seed, "job seed", vessel) if self.seed is not None else None,
            tracker=TrackerConfig(solver=SolverConfig(method=self.solver,
                                                      refine=self.solver != "posit")),
            detect=DetectConfig(labelling=LabellingConfig(viewing_side=self.viewing_side)),
            overlap_frames=self.overlap_frames)


@dataclass(frozen=True)
class _Engine:
    camera: CameraModel
    vessel: Vessel
    seed: Seed | None
    tracker: TrackerConfig
    detect: DetectConfig
    overlap_frames: int

    def context(self, reference: ReferencePose) -> RangeContext:
        return RangeContext(self.camera, self.vessel, self.seed, reference, self.tracker,
                            self.detect, self.overlap_frames)

    def holds_reference(self, start: int, end: int | None) -> bool:
        """Does frames [start, end) hold the reference frame (the seed's; else the first)?"""
        if self.seed is None:
            return start == 0
        return start <= self.seed.frame and (end is None or self.seed.frame < end)


class _Reference:
    """The job's reference pose as far as this run knows it (None until stored or found)."""

    def __init__(self, pose: ReferencePose | None) -> None:
        self.pose = pose


@dataclass(frozen=True)
class RunResult:
    """What one :func:`run_job` call did: ranges it finished, the job's status after it."""

    ranges_done: int
    status: str | None


@dataclass(frozen=True)
class _Span:
    range_id: int
    start: int
    end: int | None  # None: the job's last range reads to the end of the file
    attempts: int


@dataclass(frozen=True)
class _Job:
    job_id: int
    source_id: int
    config: JobConfig
    last_start: int
    progress: Progress | None = None


def run_job(factory: Factory, job_id: int, owner: str, progress: Progress | None = None) -> RunResult:
    """Work on a job until no range is left to claim (module docstring).

    ``progress`` is called after every stored batch (and once at the end) with the job's
    ``job`` live message (live/messages.py), e.g. to publish it on the berth's live channel.
    """
    begun = _begin(factory, job_id)
    if begun is None:
        with session_scope(factory) as session:
            return RunResult(0, job_repo.job_status(session, job_id))
    source_id, config_json, last_start = begun
    try:
        config = JobConfig.from_dict(config_json)
        engine = config.engine()
    except (VesselMotionError, ValueError, TypeError) as err:
        _fail(factory, job_id, f"bad job configuration: {err}")
        return RunResult(0, "failed")
    job = _Job(job_id, source_id, config, last_start, progress)
    reference = _Reference(_stored_reference(factory, job_id))
    done = 0
    while (span := _claim(factory, job, owner)) is not None:
        if span.attempts > MAX_ATTEMPTS:
            _fail(factory, job_id, f"frames {span.start}-{span.end}: started {span.attempts - 1} "
                  "times and never finished (its worker died each time)", (span, owner))
            break
        if _run_range(factory, job, _Run(engine, reference, span, owner)) != "done":
            break
        done += 1
    with session_scope(factory) as session:
        completed = job_repo.complete_if_done(session, job_id)
        status = job_repo.job_status(session, job_id)
        _report(session, job, job_repo.get_job(session, job_id))
    if completed:  # exactly one worker completes a job: it judges the recording's alarms
        evaluate_recording_logged(factory, source_id)
    return RunResult(done, status)


@dataclass(frozen=True)
class _Run:
    """One range being worked on by one owner."""

    engine: _Engine
    reference: _Reference
    span: _Span
    owner: str


def _begin(factory: Factory, job_id: int) -> tuple[int, dict, int] | None:
    """Mark an active job running: (source id, config document, last range's start)."""
    with session_scope(factory) as session:
        job = job_repo.get_job(session, job_id)
        if job is None or job.status not in job_repo.ACTIVE_STATUSES:
            return None
        job_repo.begin_job(session, job_id)
        starts = [r.start_frame for r in job.ranges]
        return job.source_id, dict(job.config or {}), max(starts, default=0)


def _stored_reference(factory: Factory, job_id: int) -> ReferencePose | None:
    with session_scope(factory) as session:
        stored = job_repo.get_job(session, job_id).reference
    return None if stored is None else ReferencePose.from_dict(stored)


def _store_reference(factory: Factory, job_id: int, pose: ReferencePose) -> ReferencePose:
    """Store the pose unless another worker stored one first; the stored one (the same pose:
    both come from the same frames through the same code)."""
    with session_scope(factory) as session:
        return ReferencePose.from_dict(job_repo.store_reference(session, job_id, pose.to_dict()))


def _records(factory: Factory, job: _Job, run: _Run) -> Iterator[FrameRecord]:
    """The range's records, finding the reference pose on the way when the range holds it.

    The range that holds the reference frame measures it anyway (as the CLI does): its
    first pose is the reference, so it is stored from there rather than measured twice.
    Other ranges take the stored pose, or measure it first when no one has yet.
    """
    cfg, engine, span = job.config, run.engine, run.span

    def open_frames(first: int, end: int | None) -> Iterator:
        return video_frames(cfg.video_path, cfg.fps, first, end)

    if run.reference.pose is None:
        run.reference.pose = _stored_reference(factory, job.job_id)
    if run.reference.pose is None and engine.holds_reference(span.start, span.end):
        records = measure_frames(open_frames(span.start, span.end), engine.camera, engine.vessel,
                                 engine.seed, engine.tracker, engine.detect)
        return _discovering(factory, job.job_id, records, run.reference)
    if run.reference.pose is None:
        frames = open_frames(0, None)
        try:
            found = find_reference(frames, engine.camera, engine.vessel, engine.seed,
                                   engine.tracker, engine.detect)
        except TrackingError as err:
            raise TrackingError(f"no reference pose: {err}") from err
        finally:
            frames.close()
        run.reference.pose = _store_reference(factory, job.job_id, found)
    return measure_range(engine.context(run.reference.pose), open_frames, span.start, span.end)


def _discovering(factory: Factory, job_id: int, records: Iterator[FrameRecord],
                 reference: _Reference) -> Iterator[FrameRecord]:
    """Pass records on; the first with a pose becomes the reference (stored before it is
    passed on, so no "ok" record ever precedes the reference)."""
    try:
        for record in records:
            if reference.pose is None and record.T_cam_from_vessel is not None:
                found = ReferencePose(record.index, record.T_cam_from_vessel)
                reference.pose = _store_reference(factory, job_id, found)
            yield record
    except TrackingError as err:
        if reference.pose is None:
            raise TrackingError(f"no reference pose: {err}") from err
        raise


def _claim(factory: Factory, job: _Job, owner: str) -> _Span | None:
    with session_scope(factory) as session:
        if job_repo.job_status(session, job.job_id) not in job_repo.ACTIVE_STATUSES:
            return None
        claimed = job_repo.claim_range(session, job.job_id, owner, job.config.lease_s)
        if claimed is None:
            return None
        end = None if claimed.start_frame == job.last_start else claimed.end_frame
        return _Span(claimed.id, claimed.start_frame, end, claimed.attempts)


def _run_range(factory: Factory, job: _Job, run: _Run) -> str:
    """"done", "lost" (another worker has the range), "ended" (job ended) or "failed"."""
    span, owner = run.span, run.owner
    beat = _Heartbeat(factory, job.job_id, span.range_id, owner, job.config.lease_s)
    beat.start()
    try:
        # Held back a little so that target health can mark the frames before its event.
        records = mark_before_health_events(_records(factory, job, run), health_hold(run.engine.tracker))
        outcome = _write_batches(factory, job, run, records, beat)
        if outcome == "ended":
            with session_scope(factory) as session:
                job_repo.release_range(session, span.range_id, owner)
            return outcome
        if outcome == "lost":
            return outcome
        finished = _write(factory, job, run, outcome, finish=True)
        return "done" if finished else "lost"
    except VesselMotionError as err:
        _fail(factory, job.job_id, f"frames {span.start}-{span.end if span.end is not None else 'end'}: "
              f"{err}", (span, owner))
        return "failed"
    finally:
        beat.stop()


def _write_batches(factory: Factory, job: _Job, run: _Run, records: Iterator[FrameRecord],
                   beat: _Heartbeat) -> list[FrameRecord] | str:
    """Write full batches as they come; the last, partial batch (or why it stopped) is returned."""
    batch: list[FrameRecord] = []
    for record in records:
        if beat.stop_reason:
            return beat.stop_reason
        if record.health_event is not None:
            log.warning("job %d, frame %d: target health: %s", job.job_id, record.index,
                        record.health_event.describe())
        batch.append(record)
        if len(batch) >= job.config.batch_frames:
            _write(factory, job, run, batch)
            batch = []
    return beat.stop_reason or batch


def _write(factory: Factory, job: _Job, run: _Run, batch: list[FrameRecord],
           finish: bool = False) -> bool:
    """Insert a batch of samples and refresh the progress; with ``finish`` end the range too.

    Returns False when the range could not be finished (its lease was lost meanwhile).
    """
    pose = run.reference.pose
    if pose is None:  # only records without a pose so far (before the seed, undecodable)
        assert all(r.T_cam_from_vessel is None for r in batch)
        T_reference = np.eye(4)  # multiplies no pose: every motion of the batch is NaN
    else:
        T_reference = pose.T_cam_from_vessel
    series = series_against_pose(batch, T_reference)
    with session_scope(factory) as session:
        insert_samples(session, job.source_id, rows_from_series(series))
        finished = not finish or job_repo.finish_range(session, run.span.range_id, run.owner)
        _report(session, job, job_repo.refresh_progress(session, job.job_id))
    return finished


def _report(session: Session, job: _Job, row) -> None:  # noqa: ANN001 - a ProcessingJob or None
    """Hand the job's progress to ``job.progress``; a failing listener never stops the job."""
    if job.progress is None or row is None:
        return
    source = get_source(session, job.source_id)
    try:
        job.progress(job_message(row, source.berth_id if source is not None else 0))
    except Exception:  # noqa: BLE001 - progress is a courtesy; the stored counters are the truth
        log.warning("job %d: could not publish its progress", job.job_id, exc_info=True)


def _fail(factory: Factory, job_id: int, error: str,
          failed_range: tuple[_Span, str] | None = None) -> None:
    log.error("job %d failed: %s", job_id, error)
    with session_scope(factory) as session:
        if failed_range is not None:
            span, owner = failed_range
            job_repo.finish_range(session, span.range_id, owner, status="failed")
        job_repo.fail_job(session, job_id, error)


class _Heartbeat:
    """Renews a range's lease every third of it; notes why the range must stop, if it must.

    ``stop_reason`` becomes "lost" when the lease was taken over (this worker stalled past
    it) and "ended" when the job was cancelled or failed elsewhere.
    """

    def __init__(self, factory: Factory, job_id: int, range_id: int, owner: str,
                 lease_s: float) -> None:
        self._args = (factory, job_id, range_id, owner, lease_s)
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"lease-{range_id}", daemon=True)
        self.stop_reason: str | None = None

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._halt.set()
        self._thread.join(timeout=10)

    def _run(self) -> None:
        factory, job_id, range_id, owner, lease_s = self._args
        while not self._halt.wait(lease_s / 3):
            try:
                with session_scope(factory) as session:
                    if job_repo.job_status(session, job_id) not in job_repo.ACTIVE_STATUSES:
                        self.stop_reason = "ended"
                    elif not job_repo.renew_lease(session, range_id, owner, lease_s):
                        self.stop_reason = "lost"
            except Exception:  # noqa: BLE001 - a missed beat is retried; the lease covers it
                log.warning("lease renewal of range %d failed; retrying", range_id, exc_info=True)
            if self.stop_reason:
                return
