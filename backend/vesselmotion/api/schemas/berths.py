"""Bodies of ``/api/v1/berths``."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from ...db.models import Berth

__all__ = ["BerthIn", "BerthPatch", "BerthOut", "BerthSort", "berth_out"]

BerthSort = Literal["name", "-name", "id", "-id", "created_at", "-created_at"]

_EXAMPLE = {"name": "Quay 4 north", "description": "Container berth, fenders F1-F8",
            "water_depth_m": 16.5, "quay_heading_deg": 287.0}


class BerthIn(BaseModel):
    """A new berth. ``quay_heading_deg``: the quay line's heading, degrees clockwise from
    north; ``water_depth_m``: depth at chart datum, metres. Criteria are set through
    ``/berths/{id}/criteria``."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [_EXAMPLE]})
    name: str = Field(min_length=1, max_length=200)
    description: str | None = Field(default=None, max_length=10_000)
    water_depth_m: float | None = Field(default=None, gt=0, le=1000)
    quay_heading_deg: float | None = Field(default=None, ge=0, lt=360)


class BerthPatch(BaseModel):
    """Fields to change (absent fields are kept; null clears an optional one)."""

    model_config = ConfigDict(extra="forbid",
                              json_schema_extra={"examples": [{"description": "Renovated 2025"}]})
    name: str | None = Field(default=None, min_length=1, max_length=200)
    description: str | None = Field(default=None, max_length=10_000)
    water_depth_m: float | None = Field(default=None, gt=0, le=1000)
    quay_heading_deg: float | None = Field(default=None, ge=0, lt=360)


class BerthOut(BaseModel):
    """A berth; ``criteria_preset`` is read-only here."""

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"id": 1, **_EXAMPLE, "criteria_preset": None, "created_at": "2025-06-01T12:00:00Z"}]})
    id: int
    name: str
    description: str | None
    water_depth_m: float | None
    quay_heading_deg: float | None
    criteria_preset: str | None
    created_at: datetime


def berth_out(berth: Berth) -> BerthOut:
    """The body of a berth row."""
    return BerthOut(id=berth.id, name=berth.name, description=berth.description,
                    water_depth_m=berth.water_depth_m, quay_heading_deg=berth.quay_heading_deg,
                    criteria_preset=berth.criteria_preset, created_at=berth.created_at)
