"""``POST /api/v1/recordings``: upload a video, get a processing job back at once (202).

The multipart body is streamed to ``<data_dir>/recordings/`` (never held in memory; beyond
``VM_MAX_UPLOAD_BYTES`` the upload is refused with 413). The file is then checked before
anything is stored:

- 415 when FFmpeg cannot open it as a video at all (a text file, a truncated MP4 whose
  index is missing), 422 when it opens but no frame decodes, or its frames are not the
  size the camera was calibrated at; the reason is in the body and the file is removed;
- a file cut short but still readable (MPEG-TS, Matroska) is accepted: the frames present
  are processed, a frame cut in the middle gets ``decode_error``, and ``frames_declared``
  against ``frames_total`` (with a warning) shows that frames are missing at the end.

Then, in one transaction, the source, its job (with a snapshot of the camera calibration,
vessel and seed) and the job's frame ranges are stored; only after the commit is one
``process_job`` task per range queued.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from ...db.repositories import berths, cameras, vessels
from ...db.repositories.sources import SourceSpec, create_recording
from ...db.session import session_scope
from ...errors import VideoOpenError
from ...formats.camera import camera_from_dict
from ...formats.seed import seed_from_dict
from ...formats.vessel import vessel_from_dict
from ...ingest.probe import VideoInfo, open_video_container, probe_video
from ...ingest.ranges import StreamIndex, index_stream, plan_ranges
from ...workers.job_runner import JobConfig
from ...workers.jobs import queue_job
from ..access import OperatorDep
from ..job_schemas import API_PREFIX, MAX_RANGES, RecordingAccepted, RecordingForm, links
from ..uploads import ReceivedUpload, receive_upload

__all__ = ["router", "DEFAULT_RANGE_FRAMES"]

log = logging.getLogger(__name__)

router = APIRouter(prefix=API_PREFIX, tags=["recordings"])

#: Default range length: a minute at 25 frames/s. Shorter ranges spread a recording over
#: more workers and lose less work when one dies; each start costs one detection.
DEFAULT_RANGE_FRAMES = 1500


@dataclass(frozen=True)
class _Checked:
    info: VideoInfo
    index: StreamIndex


@router.post("/recordings", status_code=202, response_model=RecordingAccepted)
async def upload_recording(request: Request, principal: OperatorDep) -> JSONResponse:
    """Upload a video (multipart: ``file`` + the fields of RecordingForm). Operator."""
    state = request.app.state
    folder = state.settings.data_dir / "recordings"
    upload = await receive_upload(request, folder, "file", state.settings.max_upload_bytes)
    try:
        form = _form(upload)
        checked = await run_in_threadpool(_check_video, upload)
        accepted = await run_in_threadpool(_store, state.sessions, form, upload, checked)
    except BaseException:
        upload.path.unlink(missing_ok=True)
        raise
    try:
        await run_in_threadpool(queue_job, state.celery, accepted.job_id, len(accepted.ranges))
    except Exception as err:  # noqa: BLE001 - the broker's failure is reported, not raised
        log.error("job %d stored but not queued: %s", accepted.job_id, err)
        raise HTTPException(503, f"job {accepted.job_id} was stored but could not be queued "
                                 f"({type(err).__name__}); POST {accepted.links.retry} once the "
                                 "task queue is reachable") from None
    return JSONResponse(accepted.model_dump(mode="json"), status_code=202,
                        headers={"Location": accepted.links.job})


def _form(upload: ReceivedUpload) -> RecordingForm:
    try:
        return RecordingForm.model_validate(upload.fields)
    except ValidationError as err:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'form'}: {e['msg']}"
                             for e in err.errors(include_url=False))
        raise HTTPException(422, f"invalid form: {problems}") from None


def _check_video(upload: ReceivedUpload) -> _Checked:
    """Probe the file (opening it, decoding its first frame) and index its packets."""
    try:
        container, _ = open_video_container(upload.path)
        container.close()
    except VideoOpenError as err:
        raise HTTPException(415, _client_words(err, upload)) from None
    try:
        info = probe_video(upload.path)
        index = index_stream(upload.path)
    except VideoOpenError as err:
        raise HTTPException(422, _client_words(err, upload)) from None
    if index.n_frames == 0:
        raise HTTPException(422, f"{upload.filename}: the video stream holds no frame")
    return _Checked(info, index)


def _client_words(err: Exception, upload: ReceivedUpload) -> str:
    """The error's message with the client's file name in place of the server's path."""
    return str(err).replace(str(upload.path), upload.filename or "upload")


def _store(sessions, form: RecordingForm, upload: ReceivedUpload,  # noqa: ANN001
           checked: _Checked) -> RecordingAccepted:
    with session_scope(sessions) as session:
        config = _job_config(session, form, upload, checked)
        bounds, warnings = _plan(form, checked)
        spec = SourceSpec(kind="recording", berth_id=form.berth_id, camera_id=form.camera_id,
                          vessel_id=form.vessel_id, uri=str(upload.path),
                          name=form.name or upload.filename[:200] or None, seed=form.seed,
                          fps=checked.index.fps or None)
        source, job = create_recording(session, spec, config.to_dict(), checked.index.n_frames,
                                       bounds)
        return RecordingAccepted(
            source_id=source.id, job_id=job.id, status=job.status,
            frames_total=checked.index.n_frames, frames_declared=checked.info.n_frames_estimate,
            fps=checked.index.fps, ranges=list(bounds), warnings=warnings,
            links=links(job.id, source.id))


def _job_config(session, form: RecordingForm, upload: ReceivedUpload,  # noqa: ANN001
                checked: _Checked) -> JobConfig:
    """Check the berth, camera (its active calibration) and vessel; the job's configuration."""
    berth = berths.get_berth(session, form.berth_id)
    camera = cameras.get_camera(session, form.camera_id)
    vessel = vessels.get_vessel(session, form.vessel_id)
    for what, found, ident in (("berth", berth, form.berth_id), ("camera", camera, form.camera_id),
                               ("vessel", vessel, form.vessel_id)):
        if found is None:
            raise HTTPException(422, f"{what} {ident} does not exist")
    if camera.berth_id != berth.id:
        raise HTTPException(422, f"camera {camera.id} belongs to berth {camera.berth_id}, "
                                 f"not to berth {berth.id}")
    calibration = cameras.active_calibration(session, camera.id)
    if calibration is None:
        raise HTTPException(422, f"camera {camera.id} has no active calibration: add one first")
    info = checked.info
    model = camera_from_dict(calibration.camera_json, f"camera {camera.id} calibration")
    if (info.width, info.height) != tuple(model.image_size_wh):
        raise HTTPException(422, f"{upload.filename}: frames are {info.width}x{info.height} but "
                                 f"camera {camera.id} was calibrated at {model.image_size_wh[0]}x"
                                 f"{model.image_size_wh[1]}: upload the video of that camera "
                                 "and resolution, or calibrate it at this one")
    parsed_vessel = vessel_from_dict(vessel.vessel_json, f"vessel {vessel.id}")
    if form.seed is None and not any(t.kind == "cuboid" for t in parsed_vessel.targets):
        raise HTTPException(422, f"vessel {vessel.id} has no cuboid target to find unaided: "
                                 "give a seed")
    if form.seed is not None:
        seed = seed_from_dict(form.seed, "seed", parsed_vessel)  # FormatError -> 422
        if seed.frame >= checked.index.n_frames:
            raise HTTPException(422, f"the seed is for frame {seed.frame} but "
                                     f"{upload.filename} has {checked.index.n_frames} frames")
    return JobConfig(video_path=str(upload.path), fps=checked.index.fps,
                     camera=calibration.camera_json, vessel=vessel.vessel_json, seed=form.seed,
                     viewing_side=form.viewing_side)


def _plan(form: RecordingForm, checked: _Checked) -> tuple[tuple[tuple[int, int], ...], list[str]]:
    index, info = checked.index, checked.info
    warnings = []
    wanted = form.ranges or min(MAX_RANGES, max(1, round(index.n_frames / DEFAULT_RANGE_FRAMES)))
    if not index.constant_rate and wanted > 1:
        warnings.append("variable frame rate: frame numbers after a seek would be estimates, "
                        "so the recording is processed as one range")
        wanted = 1
    if info.n_frames_estimate > index.n_frames:
        warnings.append(f"the container declares {info.n_frames_estimate} frames but "
                        f"{index.n_frames} are in the file: it looks truncated; the frames "
                        "present are processed")
    return plan_ranges(index.n_frames, wanted, index.keyframes), warnings
