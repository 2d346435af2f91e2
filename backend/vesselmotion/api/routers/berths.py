"""Berths: ``/api/v1/berths`` (viewers read, admins write).

A berth's name is unique (409 otherwise). A berth that still has sources cannot be
deleted (409: delete its sources first); deleting one deletes its cameras, their
calibrations and its alarm settings.
"""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Query, Request, Response

from ...db.repositories import berths as repo
from ...db.session import session_scope
from ..access import AdminDep, ViewerDep
from ..deps import SessionDep
from ..schemas.berths import BerthIn, BerthOut, BerthPatch, BerthSort, berth_out
from ..schemas.common import API_PREFIX, Id, Limit, Offset, Page, split_sort

__all__ = ["router", "found_berth"]

router = APIRouter(prefix=f"{API_PREFIX}/berths", tags=["berths"])

_NOT_FOUND = {404: {"description": "No berth with this id"}}


def found_berth(session, berth_id: int):  # noqa: ANN001, ANN201 - Session -> Berth
    """The berth, or 404."""
    berth = repo.get_berth(session, berth_id)
    if berth is None:
        raise HTTPException(404, f"berth {berth_id} does not exist")
    return berth


def _name_free(session, name: str, berth_id: int | None = None) -> None:  # noqa: ANN001
    other = repo.get_berth_by_name(session, name)
    if other is not None and other.id != berth_id:
        raise HTTPException(409, f"a berth named {name!r} exists already (id {other.id}); "
                                 "choose another name")


@router.get("", response_model=Page[BerthOut])
def list_berths(session: SessionDep, principal: ViewerDep, limit: Limit = 50,
                offset: Offset = 0, sort: BerthSort = "name",
                name: str | None = Query(None, max_length=200,
                                         description="Only berths whose name contains this "
                                                     "(case-insensitive).")) -> Page[BerthOut]:
    """Berths, a page at a time, sorted by ``sort`` (a leading ``-``: descending)."""
    column, descending = split_sort(sort)
    page = repo.page_berths(session, column, descending, limit, offset, name)
    return Page[BerthOut](items=[berth_out(b) for b in page.items], total=page.total,
                          limit=limit, offset=offset)


@router.post("", status_code=201, response_model=BerthOut,
             responses={409: {"description": "The name is in use"}})
def create_berth(body: BerthIn, request: Request, response: Response,
                 principal: AdminDep) -> BerthOut:
    """Add a berth."""
    with session_scope(request.app.state.sessions) as session:
        _name_free(session, body.name)
        berth = repo.create_berth(session, **body.model_dump())
        out = berth_out(berth)
    response.headers["Location"] = f"{API_PREFIX}/berths/{out.id}"
    return out


@router.get("/{berth_id}", response_model=BerthOut, responses=_NOT_FOUND)
def get_berth(berth_id: Id, session: SessionDep, principal: ViewerDep) -> BerthOut:
    """One berth."""
    return berth_out(found_berth(session, berth_id))


@router.patch("/{berth_id}", response_model=BerthOut,
              responses={**_NOT_FOUND, 409: {"description": "The new name is in use"}})
def update_berth(berth_id: Id, body: BerthPatch, request: Request,
                 principal: AdminDep) -> BerthOut:
    """Change a berth's name, description, depth or quay heading."""
    changes = body.model_dump(exclude_unset=True)
    if changes.get("name", "") is None:
        raise HTTPException(422, "name: a berth keeps a name; give a new one or leave it out")
    with session_scope(request.app.state.sessions) as session:
        found_berth(session, berth_id)
        if "name" in changes:
            _name_free(session, changes["name"], berth_id)
        return berth_out(repo.update_berth(session, berth_id, **changes))


@router.delete("/{berth_id}", status_code=204, response_class=Response,
               responses={**_NOT_FOUND, 409: {"description": "The berth still has sources"}})
def delete_berth(berth_id: Id, request: Request, principal: AdminDep) -> Response:
    """Delete a berth with its cameras (refused while it has sources)."""
    with session_scope(request.app.state.sessions) as session:
        found_berth(session, berth_id)
        n = repo.count_sources(session, berth_id)
        if n:
            raise HTTPException(409, f"berth {berth_id} has {n} source(s) (recordings or "
                                     "streams): delete them first (DELETE /api/v1/sources/{id})")
        repo.delete_berth(session, berth_id)
    return Response(status_code=204)
