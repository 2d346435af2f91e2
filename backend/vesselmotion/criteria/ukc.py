"""The under-keel clearance (UKC) alarm of a berth: the motion machine, on a lower limit.

Per sample, the UKC is computed from heave, roll and pitch, the tide and the berth's depth
(``vesselmotion.analysis.ukc``: ``UKC = depth + tide - draft - sinkage``). The value judged
is the **least UKC over a trailing window** of ``ukc_window_s`` (a rolling vessel's keel
dips once a roll period: the window's minimum holds the dips together, so the hold times
mean "the keel came this close throughout the hold", not "stayed this close at every
instant"). The window needs ``min_coverage`` of measured samples, like the motions'.

States ``no_data`` / ``normal`` / ``warning`` / ``alarm``, with the threshold T, the warning
margin m (``ukc_warning_margin_m``) and the hysteresis fraction h of the berth's alarm
settings, a window's least UKC u is judged as

==========  ===============  ========================
level       raised when      cleared when
==========  ===============  ========================
warning     u < T + m        u >= (T + m)·(1 + h)
alarm       u < T            u >= T·(1 + h)
==========  ===============  ========================

(the mirror of the motions' rule: the clearing threshold is h past the raising one, on
the safe side), with the same holds (``hold_s`` up, ``clear_hold_s`` down), the same
``no_data`` timeout (measurement lost: heave, roll or pitch missing, or a tide levels
series that does not cover the sample's time) and the same acknowledgements
(:class:`~vesselmotion.criteria.machine.AlarmMachine`).

Scale. The berth's UKC inputs (``berth_ukc``: depth, draft, hull, tide, threshold) are at
the scale of the motions, as the UKC endpoint reads them; the alarm, like the motion
criteria, works in **prototype** values: a 1:N model's UKC and threshold count N times
(its 10 mm is 1 m), the margin is prototype metres (default 0.5 m), and durations run
sqrt(N) faster on the model's clock (``monitor.settings_on_input_clock``). Transitions
carry prototype metres; ``criterion`` is the prototype threshold T and ``statistic`` is
``minimum``.

Transitions use the channel name ``ukc`` where the motions use a DOF name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..analysis.errors import AnalysisError
from ..analysis.ukc import UkcInputs, tide_at, ukc
from ..motion.froude import length_factor
from ..motion.series import DOF_UNITS, DOFS
from .errors import CriteriaError
from .machine import AlarmMachine, AlarmSettings, Transition
from .windows import SlidingWindow

__all__ = ["UKC_CHANNEL", "UKC_STATISTIC", "ALARM_CHANNELS", "CHANNEL_UNITS", "UkcCriterion",
           "UkcMachine", "UkcConfig", "UkcJudge"]

UKC_CHANNEL = "ukc"
"""The name of the UKC alarm where the motions' alarms name a DOF (``alarm_events.dof``)."""
UKC_STATISTIC = "minimum"
"""The statistic of the UKC alarm: the least UKC over the window."""
ALARM_CHANNELS = (*DOFS, UKC_CHANNEL)
"""Every channel an alarm event may be about: the six DOFs and ``ukc``."""
CHANNEL_UNITS = MappingProxyType({**DOF_UNITS, UKC_CHANNEL: "m"})
"""The unit of each channel's values (prototype)."""


@dataclass(frozen=True)
class UkcCriterion:
    """The UKC alarm's limit: a threshold and a warning margin, **prototype** metres.

    Attributes
    ----------
    limit : float
        Least acceptable UKC T (> 0): alarm below it.
    margin_m : float
        Warning below T + margin (> 0).
    """

    limit: float
    margin_m: float
    dof: str = UKC_CHANNEL
    statistic: str = UKC_STATISTIC

    def __post_init__(self) -> None:
        for name, value in (("threshold", self.limit), ("warning margin", self.margin_m)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise CriteriaError(f"the UKC {name} must be a finite number > 0 (prototype m), "
                                    f"got {value!r}")
        object.__setattr__(self, "limit", float(self.limit))
        object.__setattr__(self, "margin_m", float(self.margin_m))

    @property
    def unit(self) -> str:
        return "m"


class UkcMachine(AlarmMachine):
    """The alarm state of a berth's UKC, fed the window's least UKC (prototype m) in time order.

    Everything but the levels is :class:`AlarmMachine`: ``update``, ``tick``,
    ``acknowledge``, the holds and the ``no_data`` timeout (module docstring for the levels).
    """

    def __init__(self, berth: str, criterion: UkcCriterion, settings: AlarmSettings | None = None,
                 state: str = "no_data") -> None:
        if not isinstance(criterion, UkcCriterion):
            raise CriteriaError(f"a UKC machine needs a UkcCriterion, got {criterion!r}")
        super().__init__(berth, criterion, settings, state)  # type: ignore[arg-type]

    def _levels(self) -> tuple[dict[str, float], dict[str, float]]:
        c, h = self.criterion, self.settings.hysteresis
        up = {"warning": c.limit + c.margin_m, "alarm": c.limit}
        return up, {level: value * (1.0 + h) for level, value in up.items()}

    def _exceeds(self, v: float, level: str) -> bool:
        return v < self._up[level]

    def _clears(self, v: float, level: str) -> bool:
        return v >= self._down[level]


@dataclass(frozen=True)
class UkcConfig:
    """A berth's UKC inputs at the **motions' scale** (``berth_ukc``; analysis/ukc.py).

    Attributes
    ----------
    inputs : UkcInputs
        Depth below chart datum, static draft, hull (m).
    threshold_m : float
        Least acceptable UKC (m, motions' scale, > 0).
    tide_m : float or None
        A constant water level above chart datum (m); or None with a levels series:
    tide_t_s, tide_level_m : tuple of float
        Times (s, the motions' clock: POSIX seconds live) and levels (m), interpolated
        linearly; a sample outside them has no UKC (it counts as not measured).
    """

    inputs: UkcInputs
    threshold_m: float
    tide_m: float | None = None
    tide_t_s: tuple[float, ...] = ()
    tide_level_m: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if (self.tide_m is None) == (not self.tide_t_s):
            raise CriteriaError("give the UKC's tide as a constant tide_m or as a levels series "
                                "(tide_t_s, tide_level_m), one of them")
        if self.tide_m is None:
            try:
                tide_at([self.tide_t_s[0]], self.tide_t_s, self.tide_level_m)
            except AnalysisError as err:
                raise CriteriaError(f"UKC tide levels: {err}") from None
        elif not math.isfinite(float(self.tide_m)):
            raise CriteriaError(f"the UKC's tide_m must be a finite number (m), got {self.tide_m!r}")
        t = self.threshold_m
        if not (isinstance(t, (int, float)) and math.isfinite(t) and t > 0):
            raise CriteriaError(f"the UKC threshold must be a finite number > 0 (m), got {t!r}")

    def tide_at(self, t_s: float) -> float:
        """The water level at ``t_s`` (m), NaN outside the levels series."""
        if self.tide_m is not None:
            return float(self.tide_m)
        try:
            return float(tide_at([t_s], self.tide_t_s, self.tide_level_m)[0])
        except AnalysisError:
            return math.nan

    def ukc_m(self, t_s: float, motions: Sequence[float] | np.ndarray) -> float:
        """The UKC of one sample of the six motions (motions' scale m; NaN when unknown)."""
        tide = self.tide_at(t_s)
        if not math.isfinite(tide):
            return math.nan
        result = ukc([t_s], np.asarray(motions, dtype=float).reshape(1, 6), self.inputs, tide)
        return float(result.ukc_m[0])

    def criterion(self, settings: AlarmSettings, scale: float) -> UkcCriterion:
        """The prototype criterion: the threshold times N, the berth's margin."""
        return UkcCriterion(self.threshold_m * length_factor(scale), settings.ukc_warning_margin_m)


class UkcJudge:
    """The window of least UKC and the UKC machine of one berth.

    Parameters
    ----------
    berth : str
        The berth's key.
    config : UkcConfig
        Inputs at the motions' scale.
    settings : AlarmSettings
        Already on the input clock (``monitor.settings_on_input_clock``).
    scale : float
        N of a 1:N model (1: full size).
    sample_period_s : float or None
        Nominal sample spacing on the input clock (None: estimated).
    state : str
        Initial state (the last stored one on restart).
    """

    def __init__(self, berth: str, config: UkcConfig, settings: AlarmSettings, scale: float,
                 sample_period_s: float | None = None, state: str = "no_data") -> None:
        self.config = config
        self._length = length_factor(scale)
        self._window = SlidingWindow(settings.ukc_window_s, 1, settings.min_coverage,
                                     sample_period_s)
        self.machine = UkcMachine(berth, config.criterion(settings, scale), settings, state)

    def push(self, t_s: float, motions: Sequence[float] | np.ndarray) -> Transition | None:
        """One sample of the six motions at the **input's scale**; the transition it causes."""
        value = self.config.ukc_m(t_s, motions) * self._length
        self._window.push(t_s, value)
        least = self._window.reduce(np.nanmin)
        return self.machine.update(t_s, least, measured=math.isfinite(value))
