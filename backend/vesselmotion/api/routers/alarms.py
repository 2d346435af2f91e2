"""Alarm criteria per berth, the berths' alarm states, alarm events and acknowledgements.

- ``GET /api/v1/alarms/presets``: the PIANC presets (ship type x cargo handling).
- ``GET /api/v1/berths/{id}/criteria``, ``PUT`` (admin): the berth's preset, overrides and
  alarm settings, and the criteria that result.
- ``GET /api/v1/berths/{id}/alarms/state``: the live state of each judged DOF, and of the
  under-keel clearance (``dof`` ``ukc``, its event in m, statistic ``minimum``) when the
  berth has UKC settings with a ``threshold_m``.
- ``GET /api/v1/alarms/events`` (filters: berth_id, dof, state, origin, source_id, since,
  until; ``limit``/``offset``), ``GET /api/v1/alarms/events/{id}``.
- ``POST /api/v1/alarms/events/{id}/ack`` (operator) ``{"note": ...}``: acknowledge the
  current warning, alarm or no_data state; stores who and when, sends the
  ``motion.acknowledged`` webhooks; 409 when already acknowledged or when there is
  nothing to acknowledge (a return to normal, a superseded event, a recording's event).
- ``POST /api/v1/alarms/evaluations`` (admin) ``{"source_id": ...}``: judge a processed
  recording again with its berth's current criteria.

Viewers read; operators acknowledge; admins configure.
"""

from __future__ import annotations

import logging
from datetime import UTC, datetime
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request

from ...criteria import UKC_CHANNEL
from ...criteria.machine import ALARM_STATES
from ...db.repositories import alarms as alarm_repo
from ...db.repositories import sources as source_repo
from ...db.session import session_scope
from ...live.channel import app_channel
from ...live.messages import alarm_message
from ...workers import alarm_store
from ...workers.alarms import evaluate_recording
from ...workers.webhooks import queue_deliveries
from ..access import AdminDep, OperatorDep, ViewerDep, now_utc
from ..alarm_schemas import (AckIn, BerthStateOut, CriteriaIn, CriteriaOut, DofStateOut,
                             EvaluationIn, EvaluationOut, EventFilters, EventOut, EventPage,
                             PresetOut, criterion_out, event_out, preset_out)
from ..deps import SessionDep
from ..job_schemas import API_PREFIX

__all__ = ["router", "dispatch"]

log = logging.getLogger(__name__)

router = APIRouter(prefix=API_PREFIX, tags=["alarms"])

_WORST = {"normal": 0, "no_data": 1, "warning": 2, "alarm": 3}


def dispatch(request: Request, delivery_ids: tuple[int, ...] | list[int]) -> None:
    """Queue the webhook task for committed deliveries (the workers' sweep covers a failure)."""
    if not delivery_ids:
        return
    try:
        queue_deliveries(request.app.state.celery, delivery_ids)
    except Exception as err:  # noqa: BLE001 - the broker may be down: the sweep sends them
        log.warning("webhook deliveries %s not queued (the sweep will send them): %s",
                    list(delivery_ids), err)


def _setup(session: SessionDep, berth_id: int) -> alarm_store.BerthSetup:
    setup = alarm_store.berth_setup(session, berth_id)
    if setup is None:
        raise HTTPException(404, f"berth {berth_id} does not exist")
    return setup


def _criteria_out(setup: alarm_store.BerthSetup) -> CriteriaOut:
    s = setup.settings
    settings = {name: float(getattr(s, name)) for name in s.__dataclass_fields__}
    return CriteriaOut(berth_id=setup.berth_id, preset=setup.preset_key,
                       overrides=dict(setup.overrides), settings=settings,
                       settings_set=dict(setup.settings_set),
                       criteria={d: criterion_out(c, s) for d, c in setup.criteria.items()})


@router.get("/alarms/presets", response_model=list[PresetOut])
def list_presets(principal: ViewerDep) -> list[PresetOut]:
    """The PIANC criteria presets (prototype m and deg; sway zero-to-peak, the others
    peak-to-peak; the PIANC 2012 container row: significant amplitude)."""
    return [preset_out(p) for p in alarm_store.presets()]


@router.get("/berths/{berth_id}/criteria", response_model=CriteriaOut)
def get_criteria(berth_id: int, session: SessionDep, principal: ViewerDep) -> CriteriaOut:
    """What the berth is judged by."""
    return _criteria_out(_setup(session, berth_id))


@router.put("/berths/{berth_id}/criteria", response_model=CriteriaOut)
def put_criteria(berth_id: int, body: CriteriaIn, session: SessionDep,
                 principal: AdminDep) -> CriteriaOut:
    """Choose the berth's preset, overrides and alarm settings (400 with the reason when a
    value is refused). Running live monitors pick the change up within seconds."""
    settings_set = body.settings.model_dump(exclude_none=True)
    setup = alarm_store.save_criteria(session, berth_id, body.preset, body.overrides, settings_set)
    if setup is None:
        raise HTTPException(404, f"berth {berth_id} does not exist")
    return _criteria_out(setup)


@router.get("/berths/{berth_id}/alarms/state", response_model=BerthStateOut)
def berth_state(berth_id: int, session: SessionDep, principal: ViewerDep) -> BerthStateOut:
    """The live state of each DOF the berth judges (``no_data`` before any measurement).

    A berth with UKC settings and a ``threshold_m`` (the live streams judge its under-keel
    clearance) has one more entry after the DOFs: ``dof`` ``ukc``, from its last live UKC
    event (``unit`` m, ``statistic`` ``minimum``: the least UKC over ``ukc_window_s``,
    prototype), ``no_data`` before any; it counts towards ``worst`` like a DOF. Without a
    threshold (or with stored UKC settings no longer valid) there is no ``ukc`` entry.
    """
    setup = _setup(session, berth_id)
    channels = list(setup.criteria)
    if alarm_store.ukc_config(session, berth_id) is not None:
        channels.append(UKC_CHANNEL)
    latest = alarm_repo.latest_events(session, berth_id, "live", channels)
    dofs = []
    for dof in channels:
        event = latest.get(dof)
        dofs.append(DofStateOut(
            dof=dof, state=event.to_state if event else "no_data",
            since=event.at if event else None,
            acknowledged=bool(event is not None and event.ack_at is not None),
            event=event_out(event) if event else None))
    worst = max((d.state for d in dofs), key=_WORST.__getitem__, default=None)
    return BerthStateOut(berth_id=berth_id, worst=worst, dofs=dofs)


def _utc(moment: datetime | None) -> datetime | None:
    if moment is None or moment.tzinfo is not None:
        return moment
    return moment.replace(tzinfo=UTC)  # a time without offset is read as UTC


@router.get("/alarms/events", response_model=EventPage)
def list_events(session: SessionDep, principal: ViewerDep,
                filters: Annotated[EventFilters, Query()]) -> EventPage:
    """Alarm events, newest first (filters: berth, DOF, state entered, origin, source, time
    range; one page of ``limit`` from ``offset``)."""
    f = filters
    query = alarm_repo.EventQuery(f.berth_id, f.dof, f.state, f.origin, f.source_id,
                                  _utc(f.since), _utc(f.until), f.limit, f.offset)
    events, total = alarm_repo.list_events(session, query)
    return EventPage(items=[event_out(e) for e in events], total=total, limit=f.limit,
                     offset=f.offset)


@router.get("/alarms/events/{event_id}", response_model=EventOut)
def get_event(event_id: int, session: SessionDep, principal: ViewerDep) -> EventOut:
    """One alarm event."""
    event = alarm_repo.get_event(session, event_id)
    if event is None:
        raise HTTPException(404, f"alarm event {event_id} does not exist")
    return event_out(event)


@router.post("/alarms/events/{event_id}/ack", response_model=EventOut)
def acknowledge(event_id: int, body: AckIn, request: Request,
                principal: OperatorDep) -> EventOut:
    """Acknowledge the state an event entered, with a note (who and when are stored)."""
    who = principal.email or f"user {principal.user_id}"
    with session_scope(request.app.state.sessions) as session:
        try:
            done = alarm_store.acknowledge(session, event_id, (principal.user_id, who), body.note,
                                           now_utc(request), request.app.state.settings.public_url)
        except alarm_store.AckRefused as err:
            raise HTTPException(409, str(err)) from None
        if done is None:
            raise HTTPException(404, f"alarm event {event_id} does not exist")
        event, delivery_ids = done
        out, message = event_out(event), alarm_message(event, "acknowledged")
    try:
        app_channel(request.app).publish(out.berth_id, message)
    except Exception as err:  # noqa: BLE001 - stored; the live channel is best effort
        log.warning("acknowledgement of event %d not published: %s", event_id, err)
    dispatch(request, delivery_ids)
    return out


@router.post("/alarms/evaluations", response_model=EvaluationOut)
def evaluate(body: EvaluationIn, request: Request, principal: AdminDep) -> EvaluationOut:
    """Judge a processed recording again (its earlier events are replaced)."""
    with session_scope(request.app.state.sessions) as session:
        source = source_repo.get_source(session, body.source_id)
        if source is None:
            raise HTTPException(404, f"source {body.source_id} does not exist")
        if source.kind != "recording":
            raise HTTPException(409, f"source {body.source_id} is a live stream: it is judged "
                                "as it is measured")
    n = evaluate_recording(request.app.state.sessions, body.source_id)
    return EvaluationOut(source_id=body.source_id, events=n)


assert set(_WORST) == set(ALARM_STATES)
