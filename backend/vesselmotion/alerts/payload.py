"""The webhook payload (the documented JSON) and the ids that make deliveries idempotent.

Every message follows the Standard Webhooks envelope ``{"type", "timestamp", "data"}``.
An alarm transition (``type`` = ``motion.<new state>``)::

    {
      "type": "motion.alarm",
      "timestamp": "2026-05-09T07:35:25.000Z",
      "data": {
        "berth": {"id": 3, "name": "Berth 3"},
        "vessel": {"name": "MV Example"},
        "dof": "heave",
        "statistic": "peak_to_peak",
        "value": 1.2,
        "criterion": 1.0,
        "threshold": 1.0,
        "unit": "m",
        "state": "alarm",
        "previous_state": "warning",
        "time": "2026-05-09T07:35:25.000Z",
        "dashboard_url": "https://vm.example.org/#/berths/3"
      }
    }

- ``value``, ``criterion`` and ``threshold`` are prototype values in ``unit`` (m or deg) of
  ``statistic`` (peak_to_peak, zero_to_peak, significant_amplitude); ``dof`` ``ukc`` is
  the berth's under-keel clearance alarm (same types, ``motion.<state>``; ``statistic``
  ``minimum``: the least UKC over the window, m; ``criterion`` the threshold); ``value`` and
  ``threshold`` are null for ``no_data``; ``vessel`` is null when no vessel is assigned.
- ``state``/``previous_state``: ``no_data``, ``normal``, ``warning``, ``alarm``.
- ``time`` (= ``timestamp``): when the transition happened, ISO 8601 UTC.

An acknowledgement (``motion.acknowledged``) carries ``berth``, ``vessel``, ``dof``,
``state``, ``acknowledged_by``, ``note``, ``time`` and ``dashboard_url``; the test button
sends ``webhook.test`` with ``berth``, ``time`` and ``message``.

Ids: an event has one ``event_id``; each (subscription, event) pair has one message id, the
``webhook-id``, derived from both, so a retry, a manual redelivery or a worker restart
sends the same ``webhook-id`` and receivers can drop duplicates.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from ..criteria.machine import Acknowledgement, Transition
from ..criteria.ukc import CHANNEL_UNITS

__all__ = ["EVENT_TYPES", "AlarmContext", "event_type_of", "alarm_payload",
           "acknowledgement_payload", "ping_payload", "encode_body", "transition_event_id",
           "message_id"]

EVENT_TYPES = ("motion.no_data", "motion.normal", "motion.warning", "motion.alarm",
               "motion.acknowledged", "webhook.test")
"""The event types a subscription may choose from."""


@dataclass(frozen=True)
class AlarmContext:
    """What a payload says beside the event itself.

    Attributes
    ----------
    berth_id : int or str
        The berth's id in the API.
    berth_name : str
        Its display name.
    vessel_name : str or None
        The vessel at the berth, if known.
    dashboard_url : str
        Absolute link to the berth's page on the dashboard.
    clock_origin_utc : datetime or None
        UTC time of second 0 of the events' clock; None = the times are Unix seconds.
    """

    berth_id: int | str
    berth_name: str
    vessel_name: str | None
    dashboard_url: str
    clock_origin_utc: datetime | None = None

    def utc(self, t_s: float) -> datetime:
        """The UTC time of second ``t_s`` of the events' clock."""
        if self.clock_origin_utc is None:
            return datetime.fromtimestamp(t_s, UTC)
        origin = self.clock_origin_utc
        if origin.tzinfo is None:
            raise ValueError("clock_origin_utc must be timezone-aware (UTC)")
        return origin.astimezone(UTC) + timedelta(seconds=t_s)


def _iso(moment: datetime) -> str:
    return moment.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _envelope(event_type: str, moment: datetime, data: dict) -> dict:
    return {"type": event_type, "timestamp": _iso(moment), "data": data}


def _where(context: AlarmContext) -> dict:
    return {"berth": {"id": context.berth_id, "name": context.berth_name},
            "vessel": None if context.vessel_name is None else {"name": context.vessel_name}}


def event_type_of(transition: Transition) -> str:
    """``motion.<new state>``."""
    return f"motion.{transition.to_state}"


def alarm_payload(transition: Transition, context: AlarmContext) -> dict:
    """The JSON object (see the module docstring) announcing ``transition``."""
    moment = context.utc(transition.at)
    data = {**_where(context), "dof": transition.dof, "statistic": transition.statistic,
            "value": transition.value, "criterion": transition.criterion,
            "threshold": transition.threshold, "unit": CHANNEL_UNITS[transition.dof],
            "state": transition.to_state, "previous_state": transition.from_state,
            "time": _iso(moment), "dashboard_url": context.dashboard_url}
    return _envelope(event_type_of(transition), moment, data)


def acknowledgement_payload(ack: Acknowledgement, context: AlarmContext) -> dict:
    """The JSON object announcing that ``ack.by`` acknowledged a state."""
    moment = context.utc(ack.at)
    data = {**_where(context), "dof": ack.dof, "state": ack.state, "acknowledged_by": ack.by,
            "note": ack.note, "time": _iso(moment), "dashboard_url": context.dashboard_url}
    return _envelope("motion.acknowledged", moment, data)


def ping_payload(context: AlarmContext, now: datetime) -> dict:
    """The JSON object of the subscription page's test button."""
    data = {**_where(context), "time": _iso(now),
            "message": "Test message from VesselMotion: this endpoint receives its webhooks."}
    return _envelope("webhook.test", now, data)


def encode_body(payload: dict) -> bytes:
    """The request body: compact UTF-8 JSON (NaN and infinities are refused)."""
    return json.dumps(payload, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False).encode("utf-8")


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


def transition_event_id(transition: Transition) -> str:
    """A stable id of a transition (``evt_<32 hex>``), the same whenever it is recomputed."""
    t = transition
    return "evt_" + _digest(f"{t.berth}|{t.dof}|{t.from_state}|{t.to_state}|{t.at!r}")


def message_id(subscription_id: int | str, event_id: str) -> str:
    """The ``webhook-id`` (``msg_<32 hex>``) of ``event_id`` sent to one subscription.

    Derived, not random: every attempt, redelivery or restart computes the same id.
    """
    return "msg_" + _digest(f"{subscription_id}:{event_id}")
