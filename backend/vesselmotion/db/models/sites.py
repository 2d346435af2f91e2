"""Berths and the cameras that watch them, with their calibrations and stream credentials."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (JSON, Boolean, ForeignKey, Index, String, Text, UniqueConstraint, false,
                        text)
from sqlalchemy.orm import Mapped, mapped_column, relationship

from ..base import Base, utcnow
from ._checks import one_of

CALIBRATION_METHODS = ("file", "images")


class Berth(Base):
    """A berth: where a vessel lies and which motion criteria apply there.

    ``criteria_preset`` names a preset of the criteria package (its key, "<ship type> /
    <handling>"); ``criteria_overrides`` replaces single limits of it (``{"surge": 0.8}``,
    ``{"sway": {"limit": 0.5, "statistic": "significant_amplitude"}}``, ``{"yaw": null}``);
    ``alarm_settings`` the berth's own alarm settings (``criteria.AlarmSettings`` fields;
    NULL or a missing field = the default).
    """

    __tablename__ = "berths"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    description: Mapped[str | None] = mapped_column(Text)
    criteria_preset: Mapped[str | None] = mapped_column(String(100))
    criteria_overrides: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    alarm_settings: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True))
    water_depth_m: Mapped[float | None]
    quay_heading_deg: Mapped[float | None]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    cameras: Mapped[list[Camera]] = relationship(
        back_populates="berth", cascade="all, delete-orphan", passive_deletes=True)


class Camera(Base):
    """A camera at a berth. ``stream_url`` carries no credentials (see CameraCredential)."""

    __tablename__ = "cameras"
    __table_args__ = (UniqueConstraint("berth_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    berth_id: Mapped[int] = mapped_column(ForeignKey("berths.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    stream_url: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    berth: Mapped[Berth] = relationship(back_populates="cameras")
    calibrations: Mapped[list[CameraCalibration]] = relationship(
        back_populates="camera", cascade="all, delete-orphan", passive_deletes=True,
        order_by="CameraCalibration.id")


class CameraCredential(Base):
    """Stream log-in of a camera, kept apart so that no camera listing or log carries it."""

    __tablename__ = "camera_credentials"

    camera_id: Mapped[int] = mapped_column(
        ForeignKey("cameras.id", ondelete="CASCADE"), primary_key=True)
    username: Mapped[str | None] = mapped_column(String(200))
    password: Mapped[str | None] = mapped_column(String(500))
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)

    def __repr__(self) -> str:
        return f"CameraCredential(camera_id={self.camera_id!r}, <credentials hidden>)"


class CameraCalibration(Base):
    """One calibration of a camera; ``camera_json`` is a camera.json document.

    At most one calibration per camera is active (a partial unique index enforces it).
    ``method`` says where it came from: "file" (a camera.json or OpenCV YAML/XML upload)
    or "images" (board views calibrated by the server); ``report`` what came with it (the
    file name; or the board, flags, per-view RMS errors in px, skipped views).
    """

    __tablename__ = "camera_calibrations"
    __table_args__ = (one_of("method", CALIBRATION_METHODS),)
    id: Mapped[int] = mapped_column(primary_key=True)
    camera_id: Mapped[int] = mapped_column(ForeignKey("cameras.id", ondelete="CASCADE"))
    camera_json: Mapped[dict[str, Any]] = mapped_column(JSON)
    rms_px: Mapped[float | None]
    active: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    method: Mapped[str] = mapped_column(String(16), default="file", server_default="file")
    report: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    camera: Mapped[Camera] = relationship(back_populates="calibrations")


# One active calibration per camera; a partial index reads the same on SQLite and PostgreSQL.
Index("uq_camera_calibrations_active", CameraCalibration.camera_id, unique=True,
      sqlite_where=text("active"), postgresql_where=text("active"))
Index("ix_camera_calibrations_camera_id", CameraCalibration.camera_id)
