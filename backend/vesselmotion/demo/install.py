"""``vesselmotion demo install`` / ``remove``: the demo berth through the repositories.

Install (idempotent: what exists is kept, what is missing is added):

1. the demo clip (``demo.clip``: rendered once, cached);
2. berth "Demo berth" with alarm criteria on the clip's motions: roll beyond its
   criterion (an alarm), pitch close to it (a warning), the others well inside;
3. camera "Demo camera" (the clip's calibration; stream URL: the API's demo camera) and
   vessel "Demo model (synthetic, 1:100)" (the clip's two cubes and bridge block);
4. source "Demo recording": the clip submitted as a recording job, exactly as
   ``POST /api/v1/recordings`` does (probed, indexed, cut into ranges, queued after the
   commit), seeded with the clip's seed; the worker started by ``make run`` measures it;
5. source "Demo live camera": a live stream of ``<base_url>/demo/stream.mjpeg`` (the clip
   looped at its frame rate by the API itself), run by the stream manager like any camera.

Remove stops the demo stream, cancels the demo job and deletes the demo berth, vessel,
sources (with their samples and alarm events) and the cached clip.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from ..db.repositories import berths, cameras, jobs, sources, vessels
from ..db.session import make_engine, session_factory, session_scope
from ..formats.seed import seed_from_dict, seed_to_dict
from ..formats.vessel import vessel_from_dict
from ..ingest.ranges import index_stream, plan_ranges
from ..motion import froude
from ..motion.series import TRANSLATION_DOFS
from ..settings import Settings
from ..workers import alarm_store
from ..workers.celery_app import create_celery
from ..workers.job_runner import JobConfig
from ..workers.jobs import queue_job
from .clip import DEMO_FPS, DemoClip, demo_clip
from .feed import clip_folder

__all__ = ["DemoReport", "install_demo", "remove_demo", "BERTH_NAME", "DEMO_MARK",
           "STREAM_PATH"]

BERTH_NAME = "Demo berth"
CAMERA_NAME = "Demo camera"
VESSEL_NAME = "Demo model (synthetic, 1:100)"
RECORDING_NAME = "Demo recording"
STREAM_NAME = "Demo live camera"
STREAM_PATH = "/demo/stream.mjpeg"
#: What the dashboard looks for to label the demo.
DEMO_MARK = "[demo]"
_DESCRIPTION = (f"{DEMO_MARK} A synthetic 1:100 model filmed by a synthetic camera, measured "
                "through the real pipeline. Remove it with: vesselmotion demo remove")
#: Criterion / the clip's own peak-to-peak: roll above its limit, pitch at 90 % of it
#: (past the 80 % warning), the others at half.
_CRITERION_OVER_SPAN = {"surge": 2.0, "sway": 2.0, "heave": 2.0, "roll": 0.8, "pitch": 1.1,
                        "yaw": 2.0}
#: Prototype seconds (the clip is a 1:100 model: divided by 10 on its clock). The window
#: spans more than the 8 s loop, so the statistics hold still instead of flickering.
#: Half the window measured is enough for a value: a busy machine drops frames.
_ALARM_SETTINGS = {"window_s": 100.0, "hold_s": 10.0, "clear_hold_s": 30.0,
                   "no_data_timeout_s": 60.0, "min_coverage": 0.5}


@dataclass
class DemoReport:
    """What install or remove did, as lines for the terminal, and the ids involved."""

    lines: list[str] = field(default_factory=list)
    berth_id: int | None = None
    recording_id: int | None = None
    job_id: int | None = None
    stream_id: int | None = None

    def say(self, line: str) -> None:
        self.lines.append(line)


def _sessions(settings: Settings) -> tuple[sessionmaker[Session], object]:
    engine = make_engine(settings.database_url)
    return session_factory(engine), engine


def install_demo(settings: Settings, base_url: str, progress=None) -> DemoReport:  # noqa: ANN001
    """Install the demo (see the module docstring); ``base_url`` is where the API listens."""
    report = DemoReport()
    clip = demo_clip(settings.data_dir, progress)
    report.say(f"demo clip: {clip.n_frames} frames at {DEMO_FPS:g} fps in {clip.folder}")
    stream_url = base_url.rstrip("/") + STREAM_PATH
    sessions, engine = _sessions(settings)
    try:
        with session_scope(sessions) as session:
            berth_id, camera_id, vessel_id = _site(session, clip, stream_url, report)
        queued = _recording(sessions, settings, clip, (berth_id, camera_id, vessel_id), report)
        if queued is not None:
            queue_job(create_celery(settings), *queued)
            report.say(f"job {queued[0]} queued: the worker measures the demo recording")
        with session_scope(sessions) as session:
            _stream(session, clip, (berth_id, camera_id, vessel_id), stream_url, report)
    finally:
        engine.dispose()
    return report


def _site(session: Session, clip: DemoClip, stream_url: str,
          report: DemoReport) -> tuple[int, int, int]:
    berth = berths.get_berth_by_name(session, BERTH_NAME)
    if berth is None:
        # Criteria are prototype values: lengths x N (Froude), angles as they are.
        limits = {dof: round(span * _CRITERION_OVER_SPAN[dof] * length_factor(dof, _scale(clip)), 6)
                  for dof, span in clip.peak_to_peak.items()}
        berth = berths.create_berth(session, BERTH_NAME, description=_DESCRIPTION)
        alarm_store.save_criteria(session, berth.id, None, limits, dict(_ALARM_SETTINGS))
        report.say(f"berth {berth.id} {BERTH_NAME!r} created (criteria: peak-to-peak, prototype)")
    report.berth_id = berth.id
    camera = next((c for c in cameras.list_cameras(session, berth.id) if c.name == CAMERA_NAME), None)
    if camera is None:
        camera = cameras.create_camera(session, berth.id, CAMERA_NAME, stream_url=stream_url)
        report.say(f"camera {camera.id} {CAMERA_NAME!r} created")
    elif camera.stream_url != stream_url:
        cameras.update_camera(session, camera.id, stream_url=stream_url)  # the API moved
    if cameras.active_calibration(session, camera.id) is None:
        cameras.add_calibration(session, camera.id, clip.camera_json)
    vessel = vessels.get_vessel_by_name(session, VESSEL_NAME)
    if vessel is None:
        parsed = vessel_from_dict(clip.vessel_json, "demo vessel")
        rows = [(t.name, t.kind, t.points_m) for t in parsed.targets]
        vessel = vessels.create_vessel(session, VESSEL_NAME, clip.vessel_json, rows,
                                       scale=_scale(clip))
        report.say(f"vessel {vessel.id} {VESSEL_NAME!r} created")
    return berth.id, camera.id, vessel.id


def _scale(clip: DemoClip) -> float:
    return float(clip.vessel_json.get("scale", 1.0))


def length_factor(dof: str, scale: float) -> float:
    """Model -> prototype factor of a DOF's values: N for lengths, 1 for angles."""
    return froude.length_factor(scale) if dof in TRANSLATION_DOFS else 1.0


def _demo_sources(session: Session, berth_id: int, kind: str, name: str) -> list:
    return [s for s in sources.list_sources(session, berth_id) if s.kind == kind and s.name == name]


def _recording(sessions: sessionmaker[Session], settings: Settings, clip: DemoClip,
               ids: tuple[int, int, int], report: DemoReport) -> tuple[int, int] | None:
    """The demo recording and its job; (job id, ranges to queue) when a job was created."""
    berth_id, camera_id, vessel_id = ids
    with session_scope(sessions) as session:
        kept = [s for s in _demo_sources(session, berth_id, "recording", RECORDING_NAME)
                if s.jobs and s.jobs[-1].status in ("queued", "running", "done")]
        if kept:
            report.recording_id, report.job_id = kept[0].id, kept[0].jobs[-1].id
            report.say(f"recording {kept[0].id} kept (job {report.job_id} {kept[0].jobs[-1].status})")
            return None
        video = settings.data_dir / "recordings" / "demo-recording.mp4"
        video.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(clip.video, video)
        index = index_stream(video)
        seed = seed_to_dict(seed_from_dict(clip.seed_json, "demo seed",
                                           vessel_from_dict(clip.vessel_json, "demo vessel")))
        config = JobConfig(video_path=str(video), fps=index.fps, camera=clip.camera_json,
                           vessel=clip.vessel_json, seed=seed)
        bounds = plan_ranges(index.n_frames, 1, index.keyframes)
        spec = sources.SourceSpec(kind="recording", berth_id=berth_id, camera_id=camera_id,
                                  vessel_id=vessel_id, uri=str(video), name=RECORDING_NAME,
                                  seed=seed, fps=index.fps)
        source, job = sources.create_recording(session, spec, config.to_dict(), index.n_frames,
                                               bounds)
        report.recording_id, report.job_id = source.id, job.id
        report.say(f"recording {source.id} created with job {job.id} ({index.n_frames} frames)")
        return job.id, len(bounds)


def _stream(session: Session, clip: DemoClip, ids: tuple[int, int, int], url: str,
            report: DemoReport) -> None:
    berth_id, camera_id, vessel_id = ids
    for old in _demo_sources(session, berth_id, "stream", STREAM_NAME):
        if old.status == "live" and old.uri == url:
            report.stream_id = old.id
            report.say(f"live source {old.id} kept ({url})")
            return
        if old.status == "live":
            sources.set_source_status(session, old.id, "stopped")
    vessel = vessel_from_dict(clip.vessel_json, "demo vessel")
    # The same document POST /api/v1/streams stores: the seed plus the viewing side. The
    # demo camera plays the loop from wherever it is when the stream connects, so the
    # clip's frame-0 seed is only a first guess; the cubes are found unaided otherwise.
    doc = {**seed_to_dict(seed_from_dict(clip.seed_json, "demo seed", vessel)),
           "viewing_side": "starboard"}
    spec = sources.SourceSpec(kind="stream", berth_id=berth_id, camera_id=camera_id,
                              vessel_id=vessel_id, uri=url, name=STREAM_NAME, seed=doc,
                              fps=DEMO_FPS)
    source = sources.create_source(session, spec)
    sources.set_source_status(session, source.id, "live")
    report.stream_id = source.id
    report.say(f"live source {source.id} created: {url} (started by the running server)")


def remove_demo(settings: Settings, wait_s: float = 3.0) -> DemoReport:
    """Remove everything the demo installed (see the module docstring)."""
    report = DemoReport()
    sessions, engine = _sessions(settings)
    try:
        with session_scope(sessions) as session:
            berth = berths.get_berth_by_name(session, BERTH_NAME)
            stopped = _stop_all(session, None if berth is None else berth.id)
        if stopped:
            # A running server's stream manager notices within a second and writes its
            # last rows; deleting the source under it would make those writes fail.
            time.sleep(wait_s)
        with session_scope(sessions) as session:
            _delete_all(session, report)
    finally:
        engine.dispose()
    folder = clip_folder(settings.data_dir).parent
    if folder.exists():
        shutil.rmtree(folder)
        report.say(f"removed the cached clip {folder}")
    (settings.data_dir / "recordings" / "demo-recording.mp4").unlink(missing_ok=True)
    if not report.lines:
        report.say("no demo installed: nothing to remove")
    return report


def _stop_all(session: Session, berth_id: int | None) -> bool:
    if berth_id is None:
        return False
    stopped = False
    for source in sources.list_sources(session, berth_id):
        if source.kind == "stream" and source.status == "live":
            sources.set_source_status(session, source.id, "stopped")
            stopped = True
        for job in source.jobs:
            if job.status in ("queued", "running"):
                jobs.cancel_job(session, job.id)
    return stopped


def _delete_all(session: Session, report: DemoReport) -> None:
    berth = berths.get_berth_by_name(session, BERTH_NAME)
    if berth is not None:
        for source in sources.list_sources(session, berth.id):
            sources.delete_source(session, source.id)
            report.say(f"deleted source {source.id} {source.name!r} and its samples")
        berths.delete_berth(session, berth.id)
        report.say(f"deleted berth {berth.id} {BERTH_NAME!r} with its camera and alarm events")
    vessel = vessels.get_vessel_by_name(session, VESSEL_NAME)
    if vessel is not None and vessels.delete_vessel(session, vessel.id):
        report.say(f"deleted vessel {vessel.id} {VESSEL_NAME!r}")


def demo_folder(data_dir: Path) -> Path:
    """The demo's folder under the data dir (the cached clip)."""
    return clip_folder(data_dir).parent
