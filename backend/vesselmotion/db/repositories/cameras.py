"""Cameras, their calibrations (one active at a time) and their stream credentials."""

from __future__ import annotations

from typing import Any

from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session

from ..models import Camera, CameraCalibration, CameraCredential, Source
from ._paging import Page, Sort, paged

__all__ = ["create_camera", "get_camera", "list_cameras", "set_credentials", "get_credentials",
           "delete_credentials", "add_calibration", "activate_calibration",
           "active_calibration", "list_calibrations", "get_calibration", "delete_calibration",
           "page_cameras", "update_camera", "delete_camera", "count_camera_sources",
           "CAMERA_SORTS"]

#: Columns a camera listing may be sorted by.
CAMERA_SORTS = {"id": Camera.id, "name": Camera.name, "berth_id": Camera.berth_id,
                "created_at": Camera.created_at}


def create_camera(session: Session, berth_id: int, name: str,
                  stream_url: str | None = None) -> Camera:
    """Add a camera to a berth. ``stream_url`` must not carry credentials (set_credentials)."""
    camera = Camera(berth_id=berth_id, name=name, stream_url=stream_url)
    session.add(camera)
    session.flush()
    return camera


def get_camera(session: Session, camera_id: int) -> Camera | None:
    """The camera with this id, or None."""
    return session.get(Camera, camera_id)


def list_cameras(session: Session, berth_id: int) -> list[Camera]:
    """The cameras of a berth, by name."""
    query = select(Camera).where(Camera.berth_id == berth_id).order_by(Camera.name)
    return list(session.scalars(query))


def page_cameras(session: Session, berth_id: int | None = None, sort: str = "name",
                 descending: bool = False, limit: int = 50, offset: int = 0) -> Page[Camera]:
    """One page of cameras (of one berth, or all); ``sort`` one of CAMERA_SORTS."""
    query = select(Camera)
    if berth_id is not None:
        query = query.where(Camera.berth_id == berth_id)
    return paged(session, query, Camera.id, Sort(CAMERA_SORTS[sort], descending), limit, offset)


def update_camera(session: Session, camera_id: int, **changes: Any) -> Camera | None:
    """Change ``name`` and/or ``stream_url`` (no credentials in it); None when missing."""
    unknown = set(changes) - {"name", "stream_url"}
    if unknown:
        raise ValueError(f"unknown camera field(s) {sorted(unknown)}; editable: name, stream_url")
    camera = session.get(Camera, camera_id)
    if camera is None:
        return None
    for key, value in changes.items():
        setattr(camera, key, value)
    session.flush()
    return camera


def count_camera_sources(session: Session, camera_id: int) -> int:
    """How many sources were recorded or streamed with a camera."""
    return int(session.scalar(select(func.count()).select_from(Source)
                              .where(Source.camera_id == camera_id)) or 0)


def delete_camera(session: Session, camera_id: int) -> bool:
    """Delete a camera with its calibrations and credentials (refused with sources)."""
    camera = session.get(Camera, camera_id)
    if camera is None:
        return False
    session.delete(camera)
    session.flush()
    return True


def delete_credentials(session: Session, camera_id: int) -> bool:
    """Forget a camera's stream log-in; False when it had none."""
    result = session.execute(delete(CameraCredential)
                             .where(CameraCredential.camera_id == camera_id))
    return bool(result.rowcount)


def set_credentials(session: Session, camera_id: int, username: str | None,
                    password: str | None) -> CameraCredential:
    """Store (or replace) the stream log-in of a camera."""
    credential = session.get(CameraCredential, camera_id)
    if credential is None:
        credential = CameraCredential(camera_id=camera_id)
        session.add(credential)
    credential.username = username
    credential.password = password
    session.flush()
    return credential


def get_credentials(session: Session, camera_id: int) -> CameraCredential | None:
    """The stream log-in of a camera, or None."""
    return session.get(CameraCredential, camera_id)


def add_calibration(session: Session, camera_id: int, camera_json: dict[str, Any],
                    activate: bool = True, method: str = "file",
                    report: dict[str, Any] | None = None) -> CameraCalibration:
    """Store a camera.json document; ``rms_px`` is taken from it. Activate it by default.

    ``method`` "file" or "images"; ``report`` what came with it (see CameraCalibration).
    """
    rms = camera_json.get("rms_px")
    calibration = CameraCalibration(camera_id=camera_id, camera_json=camera_json,
                                    rms_px=None if rms is None else float(rms), active=False,
                                    method=method, report=report)
    session.add(calibration)
    session.flush()
    if activate:
        activate_calibration(session, calibration.id)
    return calibration


def activate_calibration(session: Session, calibration_id: int) -> CameraCalibration | None:
    """Make this calibration its camera's active one (the others become inactive)."""
    calibration = session.get(CameraCalibration, calibration_id)
    if calibration is None:
        return None
    # Deactivate first: the partial unique index allows one active row per camera.
    session.execute(update(CameraCalibration)
                    .where(CameraCalibration.camera_id == calibration.camera_id,
                           CameraCalibration.id != calibration_id)
                    .values(active=False))
    calibration.active = True
    session.flush()
    return calibration


def active_calibration(session: Session, camera_id: int) -> CameraCalibration | None:
    """The active calibration of a camera, or None."""
    query = select(CameraCalibration).where(CameraCalibration.camera_id == camera_id,
                                            CameraCalibration.active.is_(True))
    return session.scalar(query)


def list_calibrations(session: Session, camera_id: int) -> list[CameraCalibration]:
    """Every calibration of a camera, oldest first."""
    query = select(CameraCalibration).where(CameraCalibration.camera_id == camera_id)
    return list(session.scalars(query.order_by(CameraCalibration.id)))


def get_calibration(session: Session, camera_id: int,
                    calibration_id: int) -> CameraCalibration | None:
    """Calibration ``calibration_id`` of camera ``camera_id``, or None."""
    calibration = session.get(CameraCalibration, calibration_id)
    return calibration if calibration is not None and calibration.camera_id == camera_id else None


def delete_calibration(session: Session, calibration_id: int) -> bool:
    """Delete a calibration; False when it does not exist."""
    calibration = session.get(CameraCalibration, calibration_id)
    if calibration is None:
        return False
    session.delete(calibration)
    session.flush()
    return True
