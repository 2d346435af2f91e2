"""Cameras, their calibrations (one active at a time) and their stream credentials."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from ..models import Camera, CameraCalibration, CameraCredential

__all__ = ["create_camera", "get_camera", "list_cameras", "set_credentials", "get_credentials",
           "add_calibration", "activate_calibration", "active_calibration",
           "list_calibrations"]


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
                    activate: bool = True) -> CameraCalibration:
    """Store a camera.json document; ``rms_px`` is taken from it. Activate it by default."""
    rms = camera_json.get("rms_px")
    calibration = CameraCalibration(camera_id=camera_id, camera_json=camera_json,
                                    rms_px=None if rms is None else float(rms), active=False)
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
