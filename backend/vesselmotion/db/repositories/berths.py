"""Berths."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..models import Berth, Source
from ._paging import Page, Sort, paged

__all__ = ["create_berth", "get_berth", "get_berth_by_name", "list_berths", "update_berth",
           "delete_berth", "page_berths", "count_sources", "BERTH_SORTS"]

#: Columns a berth listing may be sorted by.
BERTH_SORTS = {"id": Berth.id, "name": Berth.name, "created_at": Berth.created_at}

_EDITABLE = frozenset({"name", "description", "criteria_preset", "criteria_overrides",
                       "water_depth_m", "quay_heading_deg"})


def _checked(fields: dict[str, Any]) -> dict[str, Any]:
    unknown = set(fields) - _EDITABLE
    if unknown:
        raise ValueError(f"unknown berth field(s) {sorted(unknown)}; "
                         f"editable: {sorted(_EDITABLE)}")
    return fields


def create_berth(session: Session, name: str, **details: Any) -> Berth:
    """Add a berth; ``details`` are other editable columns (description, water_depth_m...)."""
    berth = Berth(name=name, **_checked(details))
    berth.criteria_overrides = berth.criteria_overrides or {}
    session.add(berth)
    session.flush()
    return berth


def get_berth(session: Session, berth_id: int) -> Berth | None:
    """The berth with this id, or None."""
    return session.get(Berth, berth_id)


def get_berth_by_name(session: Session, name: str) -> Berth | None:
    """The berth with this name, or None."""
    return session.scalar(select(Berth).where(Berth.name == name))


def list_berths(session: Session) -> list[Berth]:
    """Every berth, by name."""
    return list(session.scalars(select(Berth).order_by(Berth.name)))


def page_berths(session: Session, sort: str = "name", descending: bool = False,
                limit: int = 50, offset: int = 0, name_contains: str | None = None) -> Page[Berth]:
    """One page of berths (``sort`` one of BERTH_SORTS; ``name_contains`` case-insensitive)."""
    query = select(Berth)
    if name_contains:
        query = query.where(func.lower(Berth.name).contains(name_contains.lower(),
                                                            autoescape=True))
    return paged(session, query, Berth.id, Sort(BERTH_SORTS[sort], descending), limit, offset)


def count_sources(session: Session, berth_id: int) -> int:
    """How many sources (recordings and streams) a berth has."""
    return int(session.scalar(select(func.count()).select_from(Source)
                              .where(Source.berth_id == berth_id)) or 0)


def update_berth(session: Session, berth_id: int, **changes: Any) -> Berth | None:
    """Change editable columns of a berth; None when it does not exist."""
    berth = session.get(Berth, berth_id)
    if berth is None:
        return None
    for key, value in _checked(changes).items():
        setattr(berth, key, value)
    session.flush()
    return berth


def delete_berth(session: Session, berth_id: int) -> bool:
    """Delete a berth (and its cameras, rules, events); False when it does not exist.

    A berth that still has sources cannot be deleted (the database refuses): delete its
    sources first, which deletes their motion samples.
    """
    berth = session.get(Berth, berth_id)
    if berth is None:
        return False
    session.delete(berth)
    session.flush()
    return True
