"""Vessels and their targets."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload

from ..models import Target, Vessel

__all__ = ["create_vessel", "add_target", "get_vessel", "get_vessel_by_name", "list_vessels",
           "delete_vessel"]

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
