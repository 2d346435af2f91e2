"""What the alarm wiring does inside one database transaction (the API and the workers share it).

- A berth's criteria: its preset (a key of the packaged PIANC table), overrides and alarm
  settings, read into a :class:`BerthSetup` and validated by the criteria package.
- :func:`store_transitions`: each transition becomes an ``alarm_events`` row and, for a
  live source, one webhook delivery per matching subscription (berth + event type), in
  the caller's transaction: an event is never stored without its deliveries, nor the
  other way round.
- :func:`acknowledge`: an operator's acknowledgement (who, when, note) and its deliveries.
- :func:`ukc_config`: a berth's under-keel clearance inputs and threshold (``berth_ukc``)
  for its UKC alarm (``criteria.ukc``); its transitions are stored like the motions', with
  ``dof`` = ``ukc``, and their webhooks have the same event types (``motion.<state>``).

Nothing here sends anything: the caller commits, then publishes on the live channel and
hands the delivery ids to the webhook task (``workers.webhooks``).
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from functools import cache
from typing import Any

from sqlalchemy.orm import Session

from ..alerts.payload import (AlarmContext, acknowledgement_payload, alarm_payload,
                              event_type_of, ping_payload, transition_event_id)
from ..analysis.errors import AnalysisError
from ..analysis.ukc import HullGeometry, UkcInputs
from ..criteria import (UKC_CHANNEL, AlarmSettings, CriteriaError, Criterion, Preset, UkcConfig,
                        berth_criteria, load_presets)
from ..criteria.machine import ACKNOWLEDGEABLE_STATES, Acknowledgement, Transition
from ..db.models import AlarmEvent, WebhookSubscription
from ..db.repositories import alarms as alarm_repo
from ..db.repositories import berths as berth_repo
from ..db.repositories import ukc as ukc_repo
from ..db.repositories import webhooks as webhook_repo

__all__ = ["presets", "preset_by_key", "alarm_settings_from", "BerthSetup", "berth_setup",
           "save_criteria", "dashboard_url", "EventWhere", "StoredEvent", "store_transitions",
           "AckRefused", "acknowledge", "enqueue_event", "test_delivery", "resume_states",
           "ukc_config"]

log = logging.getLogger(__name__)


@cache
def presets() -> tuple[Preset, ...]:
    """The packaged PIANC presets (read once)."""
    return load_presets()


def preset_by_key(key: str) -> Preset:
    """The preset whose key is ``"<ship type> / <handling>"`` (exact).

    Raises
    ------
    CriteriaError
        When there is none; the message lists the keys.
    """
    for preset in presets():
        if preset.key == key:
            return preset
    known = "; ".join(p.key for p in presets())
    raise CriteriaError(f"no criteria preset {key!r}; known: {known}")


def alarm_settings_from(doc: Mapping[str, Any] | None) -> AlarmSettings:
    """A berth's alarm settings: the defaults with the fields of ``doc`` replaced."""
    return AlarmSettings().replace(**dict(doc or {}))


@dataclass(frozen=True)
class BerthSetup:
    """What a berth is judged by (prototype values); ``settings_set`` are the settings
    the berth sets itself (the others are the defaults)."""

    berth_id: int
    name: str
    preset_key: str | None
    overrides: Mapping[str, Any]
    settings: AlarmSettings
    settings_set: Mapping[str, Any] = field(default_factory=dict)
    criteria: Mapping[str, Criterion] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """The berth's key in transitions."""
        return str(self.berth_id)


def _setup(berth_id: int, name: str, preset_key: str | None, overrides: Mapping[str, Any] | None,
           settings_doc: Mapping[str, Any] | None) -> BerthSetup:
    preset = preset_by_key(preset_key) if preset_key else None
    overrides = dict(overrides or {})
    return BerthSetup(berth_id, name, preset_key, overrides, alarm_settings_from(settings_doc),
                      dict(settings_doc or {}), berth_criteria(preset, overrides))


def berth_setup(session: Session, berth_id: int) -> BerthSetup | None:
    """The berth's criteria and settings; None when the berth does not exist.

    Raises
    ------
    CriteriaError
        When what is stored is no longer valid (a preset removed from the table).
    """
    berth = berth_repo.get_berth(session, berth_id)
    if berth is None:
        return None
    return _setup(berth.id, berth.name, berth.criteria_preset, berth.criteria_overrides,
                  berth.alarm_settings)


def save_criteria(session: Session, berth_id: int, preset_key: str | None,
                  overrides: Mapping[str, Any],
                  settings_doc: Mapping[str, Any]) -> BerthSetup | None:
    """Validate and store a berth's preset, overrides and settings (only the fields given
    in ``settings_doc`` are stored: the others follow the defaults)."""
    berth = berth_repo.get_berth(session, berth_id)
    if berth is None:
        return None
    setup = _setup(berth.id, berth.name, preset_key, overrides, settings_doc)
    berth.criteria_preset = preset_key
    berth.criteria_overrides = dict(overrides)
    berth.alarm_settings = dict(settings_doc) or None
    session.flush()
    return setup


def dashboard_url(public_url: str, berth_id: int) -> str:
    """The berth's page on the dashboard."""
    return f"{public_url.rstrip('/')}/#/berths/{berth_id}"


@dataclass(frozen=True)
class EventWhere:
    """Where transitions come from.

    Attributes
    ----------
    origin : str
        ``live`` (webhooks are sent) or ``recording`` (stored only).
    source_id : int or None
    vessel_name : str or None
        For the payloads.
    clock_origin_utc : datetime or None
        UTC of second 0 of the source's clock; None = POSIX seconds (live streams).
    public_url : str
        Base of the dashboard links.
    """

    origin: str
    source_id: int | None
    vessel_name: str | None
    clock_origin_utc: datetime | None
    public_url: str

    def context(self, setup: BerthSetup) -> AlarmContext:
        """The payloads' context for this berth."""
        return AlarmContext(setup.berth_id, setup.name, self.vessel_name,
                            dashboard_url(self.public_url, setup.berth_id), self.clock_origin_utc)


@dataclass(frozen=True)
class StoredEvent:
    """A stored transition and the deliveries queued for it."""

    event: AlarmEvent
    delivery_ids: tuple[int, ...]


def store_transitions(session: Session, setup: BerthSetup, transitions: list[Transition],
                      where: EventWhere, now: datetime) -> list[StoredEvent]:
    """Store transitions (and, for a live source, their webhook deliveries); the caller commits.

    A transition already stored (same source, DOF and time) is skipped.
    """
    context = where.context(setup)
    out = []
    for t in transitions:
        event = alarm_repo.record_event(session, alarm_repo.EventSpec(
            berth_id=setup.berth_id, dof=t.dof, from_state=t.from_state, to_state=t.to_state,
            statistic=t.statistic, value=t.value, threshold=t.threshold, criterion=t.criterion,
            window_s=_window_s(setup.settings, t.dof), t_s=t.at, at=context.utc(t.at),
            origin=where.origin, source_id=where.source_id))
        if event is None:
            continue
        ids: tuple[int, ...] = ()
        if where.origin == "live":
            outgoing = webhook_repo.OutgoingEvent(transition_event_id(t), event_type_of(t),
                                                  alarm_payload(t, context), event.id)
            ids = enqueue_event(session, setup.berth_id, outgoing, now)
        out.append(StoredEvent(event, ids))
    return out


def _window_s(settings: AlarmSettings, dof: str) -> float:
    return settings.ukc_window_s if dof == UKC_CHANNEL else settings.window_s


def enqueue_event(session: Session, berth_id: int | None, event: webhook_repo.OutgoingEvent,
                  now: datetime) -> tuple[int, ...]:
    """One delivery per active subscription wanting the event's type from the berth; their ids."""
    ids = []
    for subscription in webhook_repo.subscriptions_for(session, berth_id, event.event_type):
        new_id = webhook_repo.enqueue_delivery(session, subscription.id, event, now)
        if new_id is not None:
            ids.append(new_id)
    return tuple(ids)


class AckRefused(CriteriaError):
    """An acknowledgement that cannot be made (already made, or nothing to acknowledge)."""


def _check_acknowledgeable(session: Session, event: AlarmEvent) -> None:
    if event.ack_at is not None:
        raise AckRefused(f"event {event.id} was already acknowledged by {event.ack_by or 'a user'} "
                         f"at {event.ack_at.isoformat()}")
    if event.origin != "live":
        raise AckRefused(f"event {event.id} comes from a processed recording: only the live "
                         "state of a berth is acknowledged")
    if event.to_state not in ACKNOWLEDGEABLE_STATES:
        raise AckRefused(f"event {event.id} is a return to {event.to_state}: nothing to "
                         f"acknowledge (only {', '.join(ACKNOWLEDGEABLE_STATES)})")
    latest = alarm_repo.latest_events(session, event.berth_id, "live", [event.dof]).get(event.dof)
    if latest is not None and latest.id != event.id:
        raise AckRefused(f"event {event.id} is no longer the current state of {event.dof}: "
                         f"event {latest.id} ({latest.to_state}) followed it; acknowledge that one")


def acknowledge(session: Session, event_id: int, user: tuple[int | None, str], note: str,
                now: datetime, public_url: str) -> tuple[AlarmEvent, tuple[int, ...]] | None:
    """Acknowledge the current state of a berth's DOF; None when the event does not exist.

    Parameters
    ----------
    user : (user id or None, name)
        Who acknowledges (the name is kept even if the user is removed later).

    Raises
    ------
    AckRefused
        Already acknowledged, a recording's event, a return to normal, or superseded.
    """
    event = alarm_repo.get_event(session, event_id)
    if event is None:
        return None
    if not note.strip():
        raise AckRefused("an acknowledgement needs a note (what was done)")
    _check_acknowledgeable(session, event)
    if not alarm_repo.acknowledge_event(session, event.id, user[0], user[1], note.strip(), now):
        session.refresh(event)
        _check_acknowledgeable(session, event)  # another operator was quicker: say who
    setup = berth_setup(session, event.berth_id)
    vessel = _vessel_name(session, event.source_id)
    where = EventWhere("live", event.source_id, vessel, None, public_url)
    ack = Acknowledgement(str(event.berth_id), event.dof, event.to_state, user[1], note.strip(),
                          now.timestamp(), event.t_s)
    payload = acknowledgement_payload(ack, where.context(setup))
    outgoing = webhook_repo.OutgoingEvent(f"evt_ack_{event.id}", "motion.acknowledged", payload,
                                          event.id)
    ids = enqueue_event(session, event.berth_id, outgoing, now)
    return event, ids


def _vessel_name(session: Session, source_id: int | None) -> str | None:
    from ..db.repositories import sources, vessels

    source = sources.get_source(session, source_id) if source_id is not None else None
    vessel = vessels.get_vessel(session, source.vessel_id) if source is not None else None
    return None if vessel is None else vessel.name


def test_delivery(session: Session, subscription: WebhookSubscription, public_url: str,
                  now: datetime) -> int:
    """Queue a ``webhook.test`` message for one subscription (whatever its event types)."""
    berth = berth_repo.get_berth(session, subscription.berth_id) if subscription.berth_id else None
    context = AlarmContext(berth.id if berth else "all", berth.name if berth else "all berths",
                           None, dashboard_url(public_url, berth.id) if berth else public_url)
    event_id = f"evt_test_{uuid.uuid4().hex}"
    outgoing = webhook_repo.OutgoingEvent(event_id, "webhook.test", ping_payload(context, now))
    new_id = webhook_repo.enqueue_delivery(session, subscription.id, outgoing, now)
    assert new_id is not None  # a fresh event id cannot conflict
    return new_id


def resume_states(session: Session, setup: BerthSetup, ukc: bool = False) -> dict[str, str]:
    """DOF -> the last stored live state, for the DOFs the berth judges now (and ``ukc``
    when ``ukc``: the berth judges its under-keel clearance)."""
    channels = [*setup.criteria, *([UKC_CHANNEL] if ukc else [])]
    latest = alarm_repo.latest_events(session, setup.berth_id, "live", channels)
    return {dof: event.to_state for dof, event in latest.items()}


def ukc_config(session: Session, berth_id: int) -> UkcConfig | None:
    """The berth's UKC inputs and threshold (motions' scale) for its UKC alarm.

    None when the berth has no UKC settings, or no ``threshold_m`` (nothing to judge), or
    stored settings that are no longer valid (logged: the motions' alarms go on).
    """
    row = ukc_repo.get_ukc_settings(session, berth_id)
    if row is None or row.threshold_m is None:
        return None
    levels = row.tide_levels or {}
    try:
        hull = HullGeometry(row.length_m, row.beam_m, row.kg_m, row.lcg_m, row.bilge_radius_m)
        return UkcConfig(UkcInputs(row.depth_to_chart_datum_m, row.static_draft_m, hull),
                         float(row.threshold_m), row.tide_m,
                         tuple(float(t) for t in levels.get("t", ())),
                         tuple(float(v) for v in levels.get("level", ())))
    except (AnalysisError, CriteriaError) as err:
        log.warning("berth %d: UKC not judged: %s", berth_id, err)
        return None
