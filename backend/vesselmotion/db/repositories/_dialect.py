"""Dialect-specific statements the repositories share."""

from __future__ import annotations

from typing import Any

from sqlalchemy import Table
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session


def insert_ignoring_conflicts(session: Session, table: Table, conflict_columns: list[str]) -> Any:
    """``INSERT ... ON CONFLICT (cols) DO NOTHING`` for the session's database.

    Both SQLite and PostgreSQL support it natively, so a re-sent row is a no-op on both.
    """
    name = session.get_bind().dialect.name
    module = {"postgresql": postgresql, "sqlite": sqlite}.get(name)
    if module is None:
        raise RuntimeError(f"unsupported database dialect {name!r}: use SQLite or PostgreSQL")
    return module.insert(table).on_conflict_do_nothing(index_elements=conflict_columns)
