"""Alarm rules: presets, windows and the alarm state machine (pure).

- ``presets``: the PIANC criteria table (ship type x cargo handling) and per-berth overrides.
- ``windows``: a statistic over a sliding window, with gaps (too little data -> no value).
- ``machine``: normal / warning / alarm / no_data per berth and DOF, holds, hysteresis,
  acknowledgements; emits ``Transition`` events.
- ``monitor``: one berth: six motions in (model scale respected), transitions out.
- ``ukc``: the under-keel clearance alarm (the machine on a lower limit, channel ``ukc``).
"""

from .errors import CriteriaError
from .machine import ALARM_STATES, Acknowledgement, AlarmMachine, AlarmSettings, Transition
from .monitor import BerthConfig, BerthMonitor
from .presets import Criterion, Preset, berth_criteria, find_preset, load_presets
from .ukc import (ALARM_CHANNELS, CHANNEL_UNITS, UKC_CHANNEL, UkcConfig, UkcCriterion, UkcJudge,
                  UkcMachine)
from .windows import SlidingWindow, windowed_statistic

__all__ = ["CriteriaError", "ALARM_STATES", "Acknowledgement", "AlarmMachine", "AlarmSettings",
           "Transition", "BerthConfig", "BerthMonitor", "Criterion", "Preset", "berth_criteria",
           "find_preset", "load_presets", "SlidingWindow", "windowed_statistic", "ALARM_CHANNELS",
           "CHANNEL_UNITS", "UKC_CHANNEL", "UkcConfig", "UkcCriterion", "UkcJudge", "UkcMachine"]
