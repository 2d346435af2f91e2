"""Bodies of ``/api/v1/cameras`` and their calibrations."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from ...db.models import Camera, CameraCalibration

__all__ = ["CameraIn", "CameraPatch", "CameraOut", "CameraSort", "CredentialsIn",
           "CalibrationOut", "camera_out", "calibration_out", "CAMERA_JSON_EXAMPLE"]

CameraSort = Literal["name", "-name", "id", "-id", "berth_id", "-berth_id", "created_at",
                     "-created_at"]

CAMERA_JSON_EXAMPLE = {
    "image_size": [1920, 1080],
    "camera_matrix": [[1500.0, 0, 963.2], [0, 1500.7, 537.4], [0, 0, 1]],
    "dist_coeffs": [-0.12, 0.05, 0.0004, -0.0003, 0.0],
    "rms_px": 0.21,
}


class CameraIn(BaseModel):
    """A camera at a berth. A log-in inside ``stream_url`` (rtsp://user:pass@host/...) is
    moved to the camera's credentials and never shown again."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"berth_id": 1, "name": "cam A (quay crane 3)",
         "stream_url": "rtsp://192.0.2.10:554/stream1"}]})
    berth_id: int = Field(ge=1, le=2**31 - 1)
    name: str = Field(min_length=1, max_length=200)
    stream_url: str | None = Field(default=None, max_length=2000)


class CameraPatch(BaseModel):
    """Fields to change (absent: kept; ``stream_url`` null: removed)."""

    model_config = ConfigDict(extra="forbid",
                              json_schema_extra={"examples": [{"name": "cam A (north)"}]})
    name: str | None = Field(default=None, min_length=1, max_length=200)
    stream_url: str | None = Field(default=None, max_length=2000)


class CredentialsIn(BaseModel):
    """A camera's stream log-in (write-only: no endpoint returns it)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"username": "viewer", "password": "s3cret"}]})
    username: str = Field(min_length=1, max_length=200)
    password: str = Field(default="", max_length=500)


class CameraOut(BaseModel):
    """A camera (never its credentials: only whether it has some)."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": 3, "berth_id": 1, "name": "cam A (quay crane 3)",
         "stream_url": "rtsp://192.0.2.10:554/stream1", "has_credentials": True,
         "active_calibration_id": 7, "created_at": "2025-06-01T12:00:00Z"}]})
    id: int
    berth_id: int
    name: str
    stream_url: str | None
    has_credentials: bool
    active_calibration_id: int | None
    created_at: datetime


class CalibrationOut(BaseModel):
    """A calibration: its camera.json document, overall reprojection RMS (px) and where it
    came from. ``report`` for ``method`` "images": the board, the per-view RMS (px), views
    suggested for removal (RMS above twice the median) and views skipped with the reason;
    for "file": the file name."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": 7, "camera_id": 3, "active": True, "method": "images", "rms_px": 0.196,
         "image_size": [640, 480], "camera": CAMERA_JSON_EXAMPLE,
         "report": {"board": "chessboard:9x6:0.025", "flags": "",
                    "per_view": [{"view": "left01.jpg", "rms_px": 0.17, "drop_suggested": False}],
                    "suggested_drops": [], "skipped": []},
         "created_at": "2025-06-01T12:00:00Z"}]})
    id: int
    camera_id: int
    active: bool
    method: str
    rms_px: float | None
    image_size: list[int]
    camera: dict[str, Any]
    report: dict[str, Any] | None
    created_at: datetime


def camera_out(camera: Camera, has_credentials: bool,
               active_calibration_id: int | None) -> CameraOut:
    """The body of a camera row."""
    return CameraOut(id=camera.id, berth_id=camera.berth_id, name=camera.name,
                     stream_url=camera.stream_url, has_credentials=has_credentials,
                     active_calibration_id=active_calibration_id, created_at=camera.created_at)


def calibration_out(c: CameraCalibration) -> CalibrationOut:
    """The body of a calibration row."""
    return CalibrationOut(id=c.id, camera_id=c.camera_id, active=bool(c.active), method=c.method,
                          rms_px=c.rms_px, image_size=list(c.camera_json.get("image_size", [])),
                          camera=c.camera_json, report=c.report, created_at=c.created_at)
