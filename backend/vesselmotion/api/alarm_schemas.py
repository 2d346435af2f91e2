"""Request and response bodies of the alarm and webhook endpoints (/api/v1)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from ..alerts.payload import EVENT_TYPES, message_id
from ..criteria import CHANNEL_UNITS, AlarmSettings, Criterion, Preset
from ..db.models import (AlarmEvent, WebhookAllowEntry, WebhookAttempt, WebhookDelivery,
                         WebhookSubscription)

__all__ = ["CriterionOut", "PresetOut", "SettingsIn", "CriteriaIn", "CriteriaOut", "EventOut",
           "EventFilters", "EventPage", "DofStateOut", "BerthStateOut", "AckIn", "EvaluationIn",
           "EvaluationOut", "SubscriptionIn", "SubscriptionPatch", "SubscriptionOut",
           "SubscriptionCreated", "AttemptOut", "DeliveryOut", "DeliveryPage", "Queued",
           "AllowEntryIn", "AllowEntryOut", "State", "Dof", "Channel", "Statistic",
           "EventStatistic", "EventType",
           "criterion_out", "preset_out", "event_out", "subscription_out", "delivery_out",
           "allow_entry_out"]

State = Literal["no_data", "normal", "warning", "alarm"]
Dof = Literal["surge", "sway", "heave", "roll", "pitch", "yaw"]
Statistic = Literal["peak_to_peak", "zero_to_peak", "significant_amplitude"]
Channel = Literal["surge", "sway", "heave", "roll", "pitch", "yaw", "ukc"]
"""What an alarm event is about: a DOF, or ``ukc`` (the under-keel clearance alarm)."""
EventStatistic = Literal["peak_to_peak", "zero_to_peak", "significant_amplitude", "minimum"]
"""An event's statistic: a motion criterion's, or ``minimum`` (the least UKC, ``ukc``)."""
EventType = Literal[EVENT_TYPES]  # type: ignore[valid-type]


class CriterionOut(BaseModel):
    """A limit (prototype ``unit``) on a DOF's windowed ``statistic``; ``warning_at`` =
    warning fraction x limit (absent in a preset listing)."""

    limit: float
    statistic: Statistic
    unit: Literal["m", "deg"]
    warning_at: float | None = None


def criterion_out(c: Criterion, settings: AlarmSettings | None = None) -> CriterionOut:
    warning = None if settings is None else settings.warning_fraction * c.limit
    return CriterionOut(limit=c.limit, statistic=c.statistic, unit=c.unit, warning_at=warning)


class PresetOut(BaseModel):
    """A row of the PIANC table; ``key`` is what a berth's ``preset`` names."""

    key: str
    ship_type: str
    handling: str
    statistic: Statistic
    criteria: dict[str, CriterionOut]


def preset_out(p: Preset) -> PresetOut:
    return PresetOut(key=p.key, ship_type=p.ship_type, handling=p.handling,
                     statistic=p.row_statistic,
                     criteria={d: criterion_out(c) for d, c in p.criteria.items()})


class SettingsIn(BaseModel):
    """A berth's own alarm settings (prototype seconds); a field left out = the default:
    warning_fraction 0.8, hold_s 30, clear_hold_s 60, hysteresis 0.1, no_data_timeout_s 60,
    window_s 600, min_coverage 0.8; for the under-keel clearance alarm (a berth with UKC
    settings and a threshold) ukc_warning_margin_m 0.5 (prototype m: warning below the
    threshold plus this) and ukc_window_s 60 (the least UKC over this window is judged).
    Holds, hysteresis, timeout and coverage apply to the UKC alarm as well."""

    model_config = ConfigDict(extra="forbid")
    warning_fraction: float | None = Field(default=None, gt=0, lt=1)
    hold_s: float | None = Field(default=None, ge=0)
    clear_hold_s: float | None = Field(default=None, ge=0)
    hysteresis: float | None = Field(default=None, ge=0, lt=1)
    no_data_timeout_s: float | None = Field(default=None, gt=0)
    window_s: float | None = Field(default=None, gt=0)
    min_coverage: float | None = Field(default=None, gt=0, le=1)
    ukc_warning_margin_m: float | None = Field(default=None, gt=0)
    ukc_window_s: float | None = Field(default=None, gt=0)


class CriteriaIn(BaseModel):
    """``preset``: a key of ``GET /alarms/presets`` (null: none). ``overrides`` per DOF: a
    number replaces the limit (prototype m or deg), ``null`` removes the criterion,
    ``{"limit": .., "statistic": ..}`` replaces either."""

    model_config = ConfigDict(extra="forbid")
    preset: str | None = None
    overrides: dict[Dof, float | None | dict[str, Any]] = Field(default_factory=dict)
    settings: SettingsIn = Field(default_factory=SettingsIn)


class CriteriaOut(BaseModel):
    """What a berth is judged by: the choice as stored, the settings in force (defaults
    filled in) and the resulting criteria per DOF."""

    berth_id: int
    preset: str | None
    overrides: dict[str, Any]
    settings: dict[str, float]
    settings_set: dict[str, float]
    criteria: dict[str, CriterionOut]


class EventOut(BaseModel):
    """A transition of a berth's alarm state for one DOF, or for its under-keel clearance
    (``dof`` ``ukc``, ``statistic`` ``minimum``, m) (``t_s`` on the source's clock: POSIX
    seconds live, seconds into the video for a recording)."""

    id: int
    berth_id: int
    source_id: int | None
    origin: Literal["live", "recording"]
    dof: Channel
    from_state: State
    to_state: State
    statistic: EventStatistic
    value: float | None
    threshold: float | None
    criterion: float
    unit: Literal["m", "deg"]
    window_s: float
    t_s: float
    at: datetime
    acknowledged_by: int | None
    ack_by: str | None
    ack_note: str | None
    ack_at: datetime | None


def event_out(e: AlarmEvent) -> EventOut:
    return EventOut(id=e.id, berth_id=e.berth_id, source_id=e.source_id, origin=e.origin,
                    dof=e.dof, from_state=e.from_state, to_state=e.to_state,
                    statistic=e.statistic, value=e.value, threshold=e.threshold,
                    criterion=e.criterion, unit=CHANNEL_UNITS[e.dof], window_s=e.window_s,
                    t_s=e.t_s, at=e.at, acknowledged_by=e.acknowledged_by, ack_by=e.ack_by,
                    ack_note=e.ack_note, ack_at=e.ack_at)


class EventFilters(BaseModel):
    """Query of ``GET /alarms/events``: ``state`` is the state entered; ``since <= at <
    until`` (ISO 8601; a time without offset is UTC)."""

    berth_id: int | None = None
    dof: Channel | None = None
    state: State | None = None
    origin: Literal["live", "recording"] | None = None
    source_id: int | None = None
    since: datetime | None = None
    until: datetime | None = None
    limit: int = Field(default=100, ge=1, le=1000)
    offset: int = Field(default=0, ge=0)


class EventPage(BaseModel):
    """One page of events, newest first."""

    items: list[EventOut]
    total: int
    limit: int
    offset: int


class DofStateOut(BaseModel):
    """The live state of one judged DOF: ``no_data`` until a live stream measured it."""

    dof: Channel
    state: State
    since: datetime | None
    acknowledged: bool
    event: EventOut | None


class BerthStateOut(BaseModel):
    """A berth's live alarm state; ``worst`` ranks normal < no_data < warning < alarm."""

    berth_id: int
    worst: State | None
    dofs: list[DofStateOut]


class AckIn(BaseModel):
    """What the operator did about it."""

    model_config = ConfigDict(extra="forbid")
    note: str = Field(min_length=1, max_length=2000)


class EvaluationIn(BaseModel):
    """A processed recording to judge again with its berth's current criteria."""

    model_config = ConfigDict(extra="forbid")
    source_id: int


class EvaluationOut(BaseModel):
    source_id: int
    events: int


class SubscriptionIn(BaseModel):
    """``berth_id`` null = every berth; ``event_types`` empty = every type."""

    model_config = ConfigDict(extra="forbid")
    url: str = Field(min_length=1, max_length=2000)
    berth_id: int | None = None
    event_types: list[EventType] = Field(default_factory=list)
    description: str | None = Field(default=None, max_length=2000)


class SubscriptionPatch(BaseModel):
    """Fields to change (``active`` true re-enables one disabled after a 410)."""

    model_config = ConfigDict(extra="forbid")
    url: str | None = Field(default=None, min_length=1, max_length=2000)
    berth_id: int | None = None
    event_types: list[EventType] | None = None
    description: str | None = Field(default=None, max_length=2000)
    active: bool | None = None


class SubscriptionOut(BaseModel):
    """A subscription (its secret is shown only in the creation answer)."""

    id: int
    url: str
    berth_id: int | None
    event_types: list[str]
    description: str | None
    active: bool
    disabled_reason: str | None
    created_at: datetime


class SubscriptionCreated(SubscriptionOut):
    """The new subscription and its signing secret ``whsec_<base64>``: store it now."""

    secret: str


def subscription_out(s: WebhookSubscription) -> SubscriptionOut:
    return SubscriptionOut(id=s.id, url=s.url, berth_id=s.berth_id,
                           event_types=list(s.event_types or []), description=s.description,
                           active=s.active, disabled_reason=s.disabled_reason,
                           created_at=s.created_at)


class AttemptOut(BaseModel):
    """One attempt: ``outcome`` null while it runs, ``interrupted`` if its worker died."""

    attempt_no: int
    worker: str | None
    started_at: datetime
    finished_at: datetime | None
    outcome: str | None
    status_code: int | None
    error: str | None
    duration_s: float | None
    response_excerpt: str | None


class DeliveryOut(BaseModel):
    """One event for one subscription; ``webhook_id`` is the same on every attempt."""

    id: int
    subscription_id: int
    webhook_id: str
    event_id: str
    event_type: str
    alarm_event_id: int | None
    status: Literal["pending", "sending", "delivered", "failed"]
    attempt: int
    status_code: int | None
    error: str | None
    next_attempt_at: datetime | None
    last_attempt_at: datetime | None
    delivered_at: datetime | None
    created_at: datetime
    payload: dict[str, Any]
    attempts: list[AttemptOut]


def delivery_out(d: WebhookDelivery, attempts: list[WebhookAttempt]) -> DeliveryOut:
    return DeliveryOut(
        id=d.id, subscription_id=d.subscription_id,
        webhook_id=message_id(d.subscription_id, d.event_id),
        event_id=d.event_id, event_type=d.event_type, alarm_event_id=d.alarm_event_id,
        status=d.status, attempt=d.attempt, status_code=d.status_code, error=d.error,
        next_attempt_at=d.next_attempt_at, last_attempt_at=d.last_attempt_at,
        delivered_at=d.delivered_at, created_at=d.created_at, payload=d.payload,
        attempts=[AttemptOut(attempt_no=a.attempt_no, worker=a.worker, started_at=a.started_at,
                             finished_at=a.finished_at, outcome=a.outcome,
                             status_code=a.status_code, error=a.error, duration_s=a.duration_s,
                             response_excerpt=a.response_excerpt) for a in attempts])


class DeliveryPage(BaseModel):
    """One page of deliveries, newest first."""

    items: list[DeliveryOut]
    total: int
    limit: int
    offset: int


class Queued(BaseModel):
    """A delivery queued for sending (follow it at ``GET /webhook-deliveries/{id}``)."""

    delivery_id: int
    webhook_id: str
    status: str


class AllowEntryIn(BaseModel):
    """A CIDR (``10.20.0.0/16``, ``127.0.0.1``, ``::1``) or a host name."""

    model_config = ConfigDict(extra="forbid")
    entry: str = Field(min_length=1, max_length=255)
    note: str | None = Field(default=None, max_length=2000)


class AllowEntryOut(BaseModel):
    id: int
    entry: str
    note: str | None
    created_by: int | None
    created_at: datetime


def allow_entry_out(e: WebhookAllowEntry) -> AllowEntryOut:
    return AllowEntryOut(id=e.id, entry=e.entry, note=e.note, created_by=e.created_by,
                         created_at=e.created_at)
