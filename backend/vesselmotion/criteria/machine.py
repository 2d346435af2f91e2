"""The alarm state machine of one berth and DOF (pure: no clock, no storage).

States: ``no_data``, ``normal``, ``warning``, ``alarm``. With the criterion C, the warning
fraction f and the hysteresis h (fractions), a windowed statistic v is judged against

==========  =================  ====================
level       raised when        cleared when
==========  =================  ====================
warning     v >= f·C           v < f·C·(1 - h)
alarm       v >= C             v < C·(1 - h)
==========  =================  ====================

and a change happens only after its condition has held without a break for ``hold_s``
(raising) or ``clear_hold_s`` (clearing): at the first update whose time is at least that
long after the update where the condition began. ``normal -> alarm`` is one transition
when the alarm condition is met as soon as the warning one; ``alarm -> normal`` likewise.
An update without a value (the window had too little data) breaks every condition.

``no_data``: entered when no measurement has arrived for ``no_data_timeout_s`` (at the first
update or tick at least that long after the last measured sample). It is the initial state.
It is left at the first update that has a value, straight to the level the value is at
(no hold: the hold guards against brief motions, and the value already summarises a whole
window; no hysteresis: there is no previous level to hold on to).

The machine emits :class:`Transition` events and :class:`Acknowledgement` records; storing
them (with who and when) is the caller's business. All times are seconds on one clock.

The same machinery judges a **lower** limit (the under-keel clearance, ``criteria.ukc``): a
subclass gives its own levels and comparisons (:meth:`AlarmMachine._levels`,
``_exceeds``, ``_clears``); holds, timeouts and acknowledgements are shared.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .errors import CriteriaError
from .presets import Criterion
from .windows import TIME_TOLERANCE_S

__all__ = ["ALARM_STATES", "ACKNOWLEDGEABLE_STATES", "AlarmSettings", "Transition",
           "Acknowledgement", "AlarmMachine"]

ALARM_STATES = ("no_data", "normal", "warning", "alarm")
ACKNOWLEDGEABLE_STATES = ("no_data", "warning", "alarm")
_RANK = {"normal": 0, "warning": 1, "alarm": 2}


@dataclass(frozen=True)
class AlarmSettings:
    """How a berth judges its criteria. Durations are **prototype** seconds.

    Attributes
    ----------
    warning_fraction : float
        Early warning at this fraction of the criterion, 0 < f < 1 (0.8 = 80 %).
    hold_s : float
        How long a raising condition must hold before the state rises (>= 0).
    clear_hold_s : float
        How long a clearing condition must hold before the state falls (>= 0).
    hysteresis : float
        A level clears only below ``(1 - hysteresis)`` of its threshold, 0 <= h < 1.
    no_data_timeout_s : float
        Measurement lost this long -> ``no_data`` (> 0).
    window_s : float
        Length of the sliding window of the statistics (> 0); PIANC practice: 5-10 min.
    min_coverage : float
        Fraction of the window that must hold measured samples for a value, 0 < c <= 1.
    ukc_warning_margin_m : float
        Under-keel clearance (``criteria.ukc``): early warning when the UKC is less than
        the threshold plus this margin, **prototype** metres (> 0).
    ukc_window_s : float
        Under-keel clearance: the value judged is the least UKC over a trailing window of
        this length (> 0), so that the dips of a rolling vessel add up to a held condition.
    """

    warning_fraction: float = 0.8
    hold_s: float = 30.0
    clear_hold_s: float = 60.0
    hysteresis: float = 0.1
    no_data_timeout_s: float = 60.0
    window_s: float = 600.0
    min_coverage: float = 0.8
    ukc_warning_margin_m: float = 0.5
    ukc_window_s: float = 60.0

    def __post_init__(self) -> None:
        checks = (("warning_fraction", 0.0 < self.warning_fraction < 1.0, "in (0, 1)"),
                  ("hold_s", self.hold_s >= 0.0, ">= 0 s"),
                  ("clear_hold_s", self.clear_hold_s >= 0.0, ">= 0 s"),
                  ("hysteresis", 0.0 <= self.hysteresis < 1.0, "in [0, 1)"),
                  ("no_data_timeout_s", self.no_data_timeout_s > 0.0, "> 0 s"),
                  ("window_s", self.window_s > 0.0, "> 0 s"),
                  ("min_coverage", 0.0 < self.min_coverage <= 1.0, "in (0, 1]"),
                  ("ukc_warning_margin_m", self.ukc_warning_margin_m > 0.0, "> 0 m"),
                  ("ukc_window_s", self.ukc_window_s > 0.0, "> 0 s"))
        for name, ok, expected in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise CriteriaError(f"alarm setting {name} must be {expected}, got {value!r}")

    def replace(self, **changes: float) -> AlarmSettings:
        """A copy with some settings overridden (a berth's own values)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise CriteriaError(f"unknown alarm settings {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Transition:
    """A change of one berth's alarm state for one DOF.

    Attributes
    ----------
    berth, dof : str
        Which berth (the caller's key) and which motion.
    from_state, to_state : str
        Two of :data:`ALARM_STATES`.
    value : float or None
        The windowed statistic that decided it (prototype m or deg); None for ``no_data``.
    criterion : float
        The criterion (alarm limit) of the DOF, same unit.
    statistic : str
        The statistic ``value`` and ``criterion`` are expressed in.
    at : float
        Time of the update that made the change, seconds on the caller's clock.
    threshold : float or None
        The threshold the value was compared with (f·C, C, or a cleared one times 1 - h);
        None for ``no_data``.
    """

    berth: str
    dof: str
    from_state: str
    to_state: str
    value: float | None
    criterion: float
    statistic: str
    at: float
    threshold: float | None


@dataclass(frozen=True)
class Acknowledgement:
    """An operator's acknowledgement of a berth's current state for one DOF.

    ``transition_at`` is the time of the transition acknowledged (None when the state was
    restored rather than reached in this machine).
    """

    berth: str
    dof: str
    state: str
    by: str
    note: str
    at: float
    transition_at: float | None


class AlarmMachine:
    """The state of one berth and DOF, fed windowed statistics in time order.

    Parameters
    ----------
    berth : str
        The berth's key, copied into every event.
    criterion : Criterion
        DOF, limit and statistic.
    settings : AlarmSettings
        Warning fraction, hold times, hysteresis, timeout.
    state : str
        Initial state: ``no_data`` for a new machine, or the last stored state on restart.
    """

    def __init__(self, berth: str, criterion: Criterion, settings: AlarmSettings | None = None,
                 state: str = "no_data") -> None:
        if state not in ALARM_STATES:
            raise CriteriaError(f"alarm state must be one of {', '.join(ALARM_STATES)}, got {state!r}")
        self.berth = berth
        self.criterion = criterion
        self.settings = settings or AlarmSettings()
        self.state = state
        self.last_transition: Transition | None = None
        self.acknowledgement: Acknowledgement | None = None
        self._up, self._down = self._levels()
        self._above: dict[str, float | None] = {"warning": None, "alarm": None}
        self._below: dict[str, float | None] = {"warning": None, "alarm": None}
        self._t_last: float | None = None
        self._t_measured: float | None = None

    def _levels(self) -> tuple[dict[str, float], dict[str, float]]:
        """``(raise, clear)`` thresholds of the warning and alarm levels (an upper limit)."""
        s, limit = self.settings, self.criterion.limit
        up = {"warning": s.warning_fraction * limit, "alarm": limit}
        return up, {level: value * (1.0 - s.hysteresis) for level, value in up.items()}

    def _exceeds(self, v: float, level: str) -> bool:
        """Whether ``v`` is past the raising threshold of ``level``."""
        return v >= self._up[level]

    def _clears(self, v: float, level: str) -> bool:
        """Whether ``v`` is past the clearing threshold of ``level``."""
        return v < self._down[level]

    def _advance(self, t_s: float) -> float:
        t = float(t_s)
        if not math.isfinite(t) or (self._t_last is not None and t < self._t_last):
            raise CriteriaError(f"{self.berth}/{self.criterion.dof}: times must be finite and not "
                                f"decrease; got {t!r} after {self._t_last!r}")
        if self._t_last is None:
            self._t_measured = t  # a restored state times out counting from the first update
        self._t_last = t
        return t

    def _held(self, since: float | None, hold_s: float, t: float) -> bool:
        return since is not None and t - since >= hold_s - TIME_TOLERANCE_S

    def _emit(self, t: float, to_state: str, value: float | None,
              threshold: float | None) -> Transition:
        event = Transition(self.berth, self.criterion.dof, self.state, to_state, value,
                           self.criterion.limit, self.criterion.statistic, t, threshold)
        self.state = to_state
        self.last_transition = event
        self.acknowledgement = None
        return event

    def _reset(self) -> None:
        for onsets in (self._above, self._below):
            for level in onsets:
                onsets[level] = None

    def _track(self, t: float, v: float) -> None:
        for level in ("warning", "alarm"):
            self._above[level] = (self._above[level] if self._above[level] is not None else t) \
                if self._exceeds(v, level) else None
            self._below[level] = (self._below[level] if self._below[level] is not None else t) \
                if self._clears(v, level) else None

    def _lost(self, t: float) -> tuple[bool, Transition | None]:
        """Whether measurement is lost at ``t``, and the transition to ``no_data`` if new."""
        if t - self._t_measured < self.settings.no_data_timeout_s - TIME_TOLERANCE_S:
            return False, None
        self._reset()
        return True, None if self.state == "no_data" else self._emit(t, "no_data", None, None)

    def _raw_level(self, t: float, v: float) -> Transition:
        for level in ("alarm", "warning"):
            if self._exceeds(v, level):
                return self._emit(t, level, v, self._up[level])
        return self._emit(t, "normal", v, self._up["warning"])

    def _decide(self, t: float, v: float) -> Transition | None:
        s, rank = self.settings, _RANK[self.state]
        if rank < 2 and self._held(self._above["alarm"], s.hold_s, t):
            return self._emit(t, "alarm", v, self._up["alarm"])
        if rank < 1 and self._held(self._above["warning"], s.hold_s, t):
            return self._emit(t, "warning", v, self._up["warning"])
        below_warning = self._held(self._below["warning"], s.clear_hold_s, t)
        if rank == 2 and self._held(self._below["alarm"], s.clear_hold_s, t):
            if below_warning:
                return self._emit(t, "normal", v, self._down["warning"])
            return self._emit(t, "warning", v, self._down["alarm"])
        if rank == 1 and below_warning:
            return self._emit(t, "normal", v, self._down["warning"])
        return None

    def update(self, t_s: float, value: float | None, measured: bool = True) -> Transition | None:
        """Judge the windowed statistic at time ``t_s``; return the transition it causes, if any.

        Parameters
        ----------
        t_s : float
            Time of the sample, seconds; never earlier than the previous update.
        value : float or None
            The windowed statistic (prototype units), None (or NaN) when the window had too
            little data.
        measured : bool
            Whether this sample itself carried a measurement of the DOF (for ``no_data``).
        """
        t = self._advance(t_s)
        if measured:
            self._t_measured = t
        lost, event = self._lost(t)
        if lost:
            return event
        v = None if value is None or not math.isfinite(value) else float(value)
        if v is None:
            self._reset()
            return None
        self._track(t, v)
        if self.state == "no_data":
            return self._raw_level(t, v)
        return self._decide(t, v)

    def tick(self, t_s: float) -> Transition | None:
        """Time passes without a sample: only the ``no_data`` timeout is checked."""
        return self._lost(self._advance(t_s))[1]

    def acknowledge(self, by: str, note: str, at_s: float) -> Acknowledgement:
        """Record that ``by`` acknowledged the current (warning, alarm or no_data) state.

        Raises
        ------
        CriteriaError
            When ``by`` or ``note`` is blank, the state is ``normal``, the state was already
            acknowledged, or ``at_s`` is before the transition acknowledged.
        """
        where = f"{self.berth}/{self.criterion.dof}"
        if not str(by).strip() or not str(note).strip():
            raise CriteriaError(f"{where}: an acknowledgement needs who ('by') and a note")
        if self.state not in ACKNOWLEDGEABLE_STATES:
            raise CriteriaError(f"{where} is {self.state}; only {', '.join(ACKNOWLEDGEABLE_STATES)} "
                                "states are acknowledged")
        if self.acknowledgement is not None:
            done = self.acknowledgement
            raise CriteriaError(f"{where}: {self.state} was already acknowledged by {done.by} "
                                f"at {done.at}")
        transition_at = self.last_transition.at if self.last_transition else None
        if transition_at is not None and float(at_s) < transition_at:
            raise CriteriaError(f"{where}: acknowledgement at {at_s} is before the transition "
                                f"at {transition_at}")
        self.acknowledgement = Acknowledgement(self.berth, self.criterion.dof, self.state,
                                               str(by).strip(), str(note).strip(), float(at_s),
                                               transition_at)
        return self.acknowledgement
