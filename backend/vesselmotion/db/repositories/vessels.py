"""Vessels and their targets."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from ..models import Source, Target, Vessel
from ._paging import Page, Sort, paged

__all__ = ["create_vessel", "add_target", "get_vessel", "get_vessel_by_name", "list_vessels",
           "delete_vessel", "page_vessels", "count_vessel_sources", "get_target",
           "replace_document", "VESSEL_SORTS"]

#: Columns a vessel listing may be sorted by.
VESSEL_SORTS = {"id": Vessel.id, "name": Vessel.name, "scale": Vessel.scale,
                "created_at": Vessel.created_at}

#: (name, kind, points) with points = {point name: [x, y, z]} in vessel axes, metres.
TargetRow = tuple[str, str, Mapping[str, Sequence[float]]]


def create_vessel(session: Session, name: str, vessel_json: dict[str, Any],
                  targets: Iterable[TargetRow] = (), scale: float = 1.0) -> Vessel:
    """Add a vessel and its targets (parsed from vessel.json by the formats layer)."""
    vessel = Vessel(name=name, vessel_json=vessel_json, scale=float(scale))
    session.add(vessel)
    session.flush()
    for target_name, kind, points in targets:
        add_target(session, vessel.id, target_name, kind, points)
    return vessel


def add_target(session: Session, vessel_id: int, name: str, kind: str,
               points: Mapping[str, Sequence[float]]) -> Target:
    """Add a target: ``points`` maps point names to [x, y, z] (vessel axes, metres)."""
    stored = {key: [float(c) for c in xyz] for key, xyz in points.items()}
    target = Target(vessel_id=vessel_id, name=name, kind=kind, points=stored)
    session.add(target)
    session.flush()
    return target


def get_vessel(session: Session, vessel_id: int) -> Vessel | None:
    """The vessel with its targets loaded, or None."""
    query = select(Vessel).options(selectinload(Vessel.targets)).where(Vessel.id == vessel_id)
    return session.scalar(query)


def get_vessel_by_name(session: Session, name: str) -> Vessel | None:
    """The vessel with this name (targets loaded), or None."""
    query = select(Vessel).options(selectinload(Vessel.targets)).where(Vessel.name == name)
    return session.scalar(query)


def list_vessels(session: Session) -> list[Vessel]:
    """Every vessel, by name."""
    return list(session.scalars(select(Vessel).order_by(Vessel.name)))


def delete_vessel(session: Session, vessel_id: int) -> bool:
    """Delete a vessel and its targets; False when it does not exist (refused with sources)."""
    vessel = session.get(Vessel, vessel_id)
    if vessel is None:
        return False
    session.delete(vessel)
    session.flush()
    return True


def page_vessels(session: Session, sort: str = "name", descending: bool = False,
                 limit: int = 50, offset: int = 0) -> Page[Vessel]:
    """One page of vessels (targets loaded); ``sort`` one of VESSEL_SORTS."""
    query = select(Vessel).options(selectinload(Vessel.targets))
    return paged(session, query, Vessel.id, Sort(VESSEL_SORTS[sort], descending), limit, offset)


def count_vessel_sources(session: Session, vessel_id: int) -> int:
    """How many sources measure a vessel."""
    return int(session.scalar(select(func.count()).select_from(Source)
                              .where(Source.vessel_id == vessel_id)) or 0)


def get_target(session: Session, vessel_id: int, target_id: int) -> Target | None:
    """Target ``target_id`` of vessel ``vessel_id``, or None."""
    target = session.get(Target, target_id)
    return target if target is not None and target.vessel_id == vessel_id else None


def replace_document(session: Session, vessel_id: int, vessel_json: dict[str, Any]) -> None:
    """Store a new vessel.json document for a vessel (same targets, e.g. with mesh faces)."""
    vessel = session.get(Vessel, vessel_id)
    if vessel is None:
        raise ValueError(f"vessel {vessel_id} does not exist")
    vessel.vessel_json = vessel_json
    session.flush()
