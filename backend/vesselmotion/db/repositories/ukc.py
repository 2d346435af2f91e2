"""A berth's under-keel clearance inputs (``berth_ukc``): read and replace."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from ..models import BerthUkc, Source

__all__ = ["UKC_FIELDS", "get_ukc_settings", "put_ukc_settings", "latest_source_id"]

UKC_FIELDS = ("depth_to_chart_datum_m", "static_draft_m", "length_m", "beam_m", "kg_m", "lcg_m",
              "bilge_radius_m", "tide_m", "tide_levels", "threshold_m")


def get_ukc_settings(session: Session, berth_id: int) -> BerthUkc | None:
    """The berth's UKC inputs, or None when none were stored."""
    return session.get(BerthUkc, berth_id)


def put_ukc_settings(session: Session, berth_id: int, values: dict[str, Any]) -> BerthUkc:
    """Store (replace) the berth's UKC inputs; ``values`` holds every one of :data:`UKC_FIELDS`."""
    unknown = set(values) - set(UKC_FIELDS)
    if unknown:
        raise ValueError(f"unknown UKC fields: {', '.join(sorted(unknown))}")
    row = session.get(BerthUkc, berth_id)
    if row is None:
        row = BerthUkc(berth_id=berth_id)
        session.add(row)
    for name in UKC_FIELDS:
        setattr(row, name, values.get(name))
    session.flush()
    return row


def latest_source_id(session: Session, berth_id: int) -> int | None:
    """The berth's most recently created source, or None."""
    return session.scalar(select(Source.id).where(Source.berth_id == berth_id).order_by(Source.id.desc()).limit(1))
