"""The messages of the live channel (JSON objects; every one has ``type`` and ``source_id``).

- ``sample``: one frame of a live stream: ``t`` (capture time, POSIX seconds UTC),
  ``frame``, ``surge``, ``sway``, ``heave`` (m), ``roll``, ``pitch``, ``yaw`` (deg),
  ``rms_px``, ``n_points``, ``status``; motions are ``null`` when ``status`` is not "ok".
  Kept in the berth's recent window.
- ``gap``: frames ``first_frame .. first_frame + n_frames - 1`` never arrived between
  ``t_before`` and ``t_after`` (they are stored as ``no_signal`` rows).
- ``health``: a stream's figures (see ``StreamHealth``), about once a second.
- ``alarm``: a berth's alarm state changed for one DOF (``kind`` = ``transition``) or an
  operator acknowledged it (``kind`` = ``acknowledged``): ``event_id``, ``dof``,
  ``from_state``, ``to_state``, ``statistic``, ``value``, ``threshold``, ``criterion``
  (prototype m or deg, ``unit``; value and threshold ``null`` for no_data), ``window_s``,
  (``dof`` ``ukc``: the under-keel clearance alarm, ``statistic`` ``minimum``, m),
  ``t`` (POSIX seconds), ``at`` (ISO 8601 UTC), ``ack_by``, ``ack_at``, ``ack_note``.
"""

from __future__ import annotations

from typing import Any

from ..ingest.stream_parts import SAMPLE_FIELDS, Gap, Row
from ..criteria.ukc import CHANNEL_UNITS

__all__ = ["sample_message", "gap_message", "health_message", "alarm_message", "sample_key"]


def sample_message(source_id: int, berth_id: int, row: Row) -> dict[str, Any]:
    """The ``sample`` message of a row in SAMPLE_FIELDS order."""
    fields = dict(zip(SAMPLE_FIELDS, row))
    fields["t"] = fields.pop("t_s")
    return {"type": "sample", "source_id": source_id, "berth_id": berth_id, **fields}


def gap_message(source_id: int, berth_id: int, gap: Gap) -> dict[str, Any]:
    """The ``gap`` message of frames that never arrived."""
    return {"type": "gap", "source_id": source_id, "berth_id": berth_id,
            "first_frame": gap.first_index, "n_frames": gap.n_frames,
            "t_before": gap.t_before_s, "t_after": gap.t_after_s}


def health_message(source_id: int, berth_id: int, health: dict[str, Any]) -> dict[str, Any]:
    """The ``health`` message of a stream."""
    return {"type": "health", "source_id": source_id, "berth_id": berth_id, **health}


def job_message(job: Any, berth_id: int) -> dict[str, Any]:
    """The ``job`` message: a recording job's progress (an object with the columns of
    ``processing_jobs`` as attributes); ``eta_s`` from the job's own rate, None when unknown."""
    eta_s = None
    if job.status == "running" and job.fps and job.frames_total is not None:
        eta_s = max(job.frames_total - job.frames_done, 0) / job.fps
    return {"type": "job", "job_id": job.id, "source_id": job.source_id, "berth_id": berth_id,
            "status": job.status, "frames_total": job.frames_total, "frames_done": job.frames_done,
            "frames_lost": job.frames_lost, "fps": job.fps, "eta_s": eta_s}


def alarm_message(event: Any, kind: str = "transition") -> dict[str, Any]:
    """The ``alarm`` message of a stored alarm event (an object with the columns of
    ``alarm_events`` as attributes)."""
    ack_at = event.ack_at.isoformat() if event.ack_at is not None else None
    return {"type": "alarm", "kind": kind, "source_id": event.source_id,
            "berth_id": event.berth_id, "event_id": event.id, "dof": event.dof,
            "from_state": event.from_state, "to_state": event.to_state,
            "statistic": event.statistic, "value": event.value, "threshold": event.threshold,
            "criterion": event.criterion, "unit": CHANNEL_UNITS[event.dof],
            "window_s": event.window_s, "t": event.t_s, "at": event.at.isoformat(),
            "ack_by": event.ack_by, "ack_at": ack_at, "ack_note": event.ack_note}


def sample_key(message: dict[str, Any]) -> tuple[int, int] | None:
    """``(source_id, frame)`` of a sample message, None for other types."""
    if message.get("type") != "sample":
        return None
    return int(message["source_id"]), int(message["frame"])
