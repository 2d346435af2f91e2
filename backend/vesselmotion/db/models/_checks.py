"""Helpers for portable enumerations: a short string column plus a CHECK constraint.

Native enums differ between SQLite and PostgreSQL (and need their own migrations on
PostgreSQL); a CHECK over a VARCHAR behaves the same on both.
"""

from __future__ import annotations

from sqlalchemy import CheckConstraint


def one_of(column: str, values: tuple[str, ...]) -> CheckConstraint:
    """``CHECK (column IN (...))`` named ``ck_<table>_<column>``."""
    listed = ", ".join(f"'{v}'" for v in values)
    return CheckConstraint(f"{column} IN ({listed})", name=column)
