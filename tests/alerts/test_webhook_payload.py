"""The documented payload, field by field, and the stable event and message ids."""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime

import pytest

from vesselmotion.alerts import (EVENT_TYPES, AlarmContext, acknowledgement_payload,
                                 alarm_payload, encode_body, message_id, ping_payload,
                                 transition_event_id)
from vesselmotion.criteria import Acknowledgement, Transition

AT = datetime(2026, 5, 9, 7, 35, 25, tzinfo=UTC)
CONTEXT = AlarmContext(3, "Berth 3", "MV Example", "https://vm.example.org/berths/3")
ALARM = Transition("3", "heave", "warning", "alarm", 1.2, 1.0, "peak_to_peak", AT.timestamp(), 1.0)


def test_alarm_payload_is_the_documented_json() -> None:
    assert alarm_payload(ALARM, CONTEXT) == {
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
            "dashboard_url": "https://vm.example.org/berths/3",
        },
    }


def test_no_data_angles_and_clock_origin() -> None:
    lost = Transition("3", "roll", "normal", "no_data", None, 3.0, "peak_to_peak", 90.5, None)
    context = AlarmContext(3, "Berth 3", None, "https://vm/b/3", clock_origin_utc=AT)
    payload = alarm_payload(lost, context)
    assert payload["type"] == "motion.no_data"
    assert payload["data"]["value"] is None and payload["data"]["threshold"] is None
    assert payload["data"]["unit"] == "deg" and payload["data"]["vessel"] is None
    assert payload["data"]["time"] == "2026-05-09T07:36:55.500Z"   # 90.5 s after the origin
    with pytest.raises(ValueError, match="timezone-aware"):
        AlarmContext(3, "B", None, "u", datetime(2026, 5, 9)).utc(0.0)


def test_acknowledgement_and_ping_payloads() -> None:
    ack = Acknowledgement("3", "heave", "alarm", "ana", "crane 2 stopped", AT.timestamp(), AT.timestamp())
    data = acknowledgement_payload(ack, CONTEXT)
    assert data["type"] == "motion.acknowledged"
    assert (data["data"]["acknowledged_by"], data["data"]["note"], data["data"]["state"]) == \
        ("ana", "crane 2 stopped", "alarm")
    ping = ping_payload(CONTEXT, AT)
    assert ping["type"] == "webhook.test" and ping["data"]["berth"] == {"id": 3, "name": "Berth 3"}
    assert {alarm_payload(ALARM, CONTEXT)["type"], data["type"], ping["type"]} <= set(EVENT_TYPES)


def test_body_is_compact_utf8_json_without_nan() -> None:
    payload = alarm_payload(ALARM, AlarmContext(3, "Kai Süd", None, "https://vm/b/3"))
    body = encode_body(payload)
    assert json.loads(body) == payload and b" " not in body.replace(b"Kai S", b"")
    assert "Kai Süd".encode() in body
    with pytest.raises(ValueError):
        encode_body({"value": math.nan})
    assert encode_body({}) == b"{}"


def test_ids_are_stable_and_distinct() -> None:
    event = transition_event_id(ALARM)
    assert event == transition_event_id(Transition(*vars(ALARM).values()))  # recomputed later
    assert event.startswith("evt_") and len(event) == 36
    other = Transition("3", "heave", "warning", "alarm", 1.2, 1.0, "peak_to_peak", AT.timestamp() + 1, 1.0)
    assert transition_event_id(other) != event
    msg = message_id(7, event)
    assert msg == message_id(7, event) and msg.startswith("msg_") and len(msg) == 36
    assert message_id(8, event) != msg and message_id(7, transition_event_id(other)) != msg
