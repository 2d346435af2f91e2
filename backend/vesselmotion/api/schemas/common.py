"""Pieces every listing shares: a page envelope and the paging/sorting query parameters."""

from __future__ import annotations

from typing import Annotated, Generic, TypeVar

from fastapi import Path, Query
from pydantic import BaseModel, Field

__all__ = ["Page", "Limit", "Offset", "split_sort", "API_PREFIX", "MAX_ID", "Id", "IdFilter"]

API_PREFIX = "/api/v1"
T = TypeVar("T")
#: Ids are 32-bit row numbers: a larger one names nothing (422, not a database overflow).
MAX_ID = 2**31 - 1

Id = Annotated[int, Path(ge=1, le=MAX_ID, description="A row id.")]
IdFilter = Annotated[int | None, Query(ge=1, le=MAX_ID)]

Limit = Annotated[int, Query(ge=1, le=500, description="Items per page (1-500).")]
Offset = Annotated[int, Query(ge=0, description="Items skipped before this page.")]


class Page(BaseModel, Generic[T]):
    """One page of a listing: ``items``, and ``total`` = items of the whole (filtered) listing."""

    items: list[T]
    total: int = Field(examples=[42])
    limit: int = Field(examples=[50])
    offset: int = Field(examples=[0])


def split_sort(sort: str) -> tuple[str, bool]:
    """``"-name"`` -> ("name", True): a leading minus sorts descending."""
    return (sort[1:], True) if sort.startswith("-") else (sort, False)
