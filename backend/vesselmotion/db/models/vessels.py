"""Vessels (or physical models) and the rigid targets on them (vessel.json)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from ..base import Base, utcnow
from ._checks import one_of

TARGET_KINDS = ("cuboid", "points", "aruco")


class Vessel(Base):
    """A vessel; ``vessel_json`` is the vessel.json document it was created from.

    ``scale`` is N of a 1:N model (1 = full size).
    """

    __tablename__ = "vessels"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    scale: Mapped[float] = mapped_column(default=1.0)
    vessel_json: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    targets: Mapped[list[Target]] = relationship(
        back_populates="vessel", cascade="all, delete-orphan", passive_deletes=True,
        order_by="Target.id")


class Target(Base):
    """A rigid target: named 3-D points in vessel axes, metres ({"+x-y+z": [x, y, z]})."""

    __tablename__ = "targets"
    __table_args__ = (UniqueConstraint("vessel_id", "name"), one_of("kind", TARGET_KINDS))

    id: Mapped[int] = mapped_column(primary_key=True)
    vessel_id: Mapped[int] = mapped_column(
        ForeignKey("vessels.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(16))
    points: Mapped[dict[str, list[float]]] = mapped_column(JSON)

    vessel: Mapped[Vessel] = relationship(back_populates="targets")
