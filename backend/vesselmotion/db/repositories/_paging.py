"""Pages of a listing: ``limit``/``offset``, one sort column, and the total count."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

__all__ = ["Page", "Sort", "paged"]

T = TypeVar("T")


@dataclass(frozen=True)
class Sort:
    """Sort by ``column`` (a mapped attribute), descending when ``descending``; ties by id."""

    column: Any
    descending: bool = False


@dataclass(frozen=True)
class Page(Generic[T]):
    """``items`` of one page and ``total``, the rows of the whole (filtered) listing."""

    items: list[T]
    total: int


def paged(session: Session, query: Select, id_column: Any, sort: Sort, limit: int,
          offset: int) -> Page:
    """Run ``query`` (entities) for one page, ordered by ``sort`` then by ``id_column``."""
    if limit < 1 or offset < 0:
        raise ValueError(f"limit must be >= 1 and offset >= 0, got {limit} and {offset}")
    total = session.scalar(select(func.count()).select_from(query.order_by(None).subquery()))
    order = sort.column.desc() if sort.descending else sort.column.asc()
    tie = id_column.desc() if sort.descending else id_column.asc()
    items = list(session.scalars(query.order_by(order, tie).limit(limit).offset(offset)))
    return Page(items, int(total or 0))
