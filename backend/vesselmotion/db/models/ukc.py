"""A berth's under-keel clearance inputs (analysis/ukc.py; docs/formats-analysis.md)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey
from sqlalchemy.orm import Mapped, mapped_column

from ..base import Base, utcnow


class BerthUkc(Base):
    """The depth, tide, vessel dimensions and threshold for a berth's UKC; metres.

    ``depth_to_chart_datum_m``: the bed below chart datum at the berth; ``static_draft_m``,
    ``length_m`` and ``beam_m`` of the flat keel, ``kg_m`` (NULL: the draft), ``lcg_m``,
    ``bilge_radius_m``: the vessel's (at the scale of its motions); the tide either a
    constant ``tide_m`` above chart datum or ``tide_levels`` ``{"t": [...], "level": [...]}``
    (seconds on the motions' clock: UNIX seconds for live streams); ``threshold_m``: the
    least acceptable UKC (NULL: none).
    """

    __tablename__ = "berth_ukc"

    berth_id: Mapped[int] = mapped_column(ForeignKey("berths.id", ondelete="CASCADE"), primary_key=True)
    depth_to_chart_datum_m: Mapped[float]
    static_draft_m: Mapped[float]
    length_m: Mapped[float]
    beam_m: Mapped[float]
    kg_m: Mapped[float | None]
    lcg_m: Mapped[float] = mapped_column(default=0.0)
    bilge_radius_m: Mapped[float] = mapped_column(default=0.0)
    tide_m: Mapped[float | None]
    tide_levels: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True))
    threshold_m: Mapped[float | None]
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)
