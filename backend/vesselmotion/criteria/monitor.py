"""A berth's alarms: the six motions in, windowed statistics per DOF, transitions out.

Criteria and alarm settings are **prototype** values. A 1:N physical model is judged by
Froude's law (``vesselmotion.motion.froude``): its lengths count N times (a 1:100 model's
10 mm is 1 m) and its times sqrt(N) times (its 1 minute is 10 prototype minutes). The
monitor therefore multiplies surge, sway and heave by N, leaves angles alone, and runs the
windows and the state machines on the **input clock** with every duration divided by
sqrt(N) (a 10-minute prototype window is 1 minute of a 1:100 model's record). Transition
and acknowledgement times are thus on the clock of the samples given; values and criteria
are prototype values.

A berth with UKC inputs (``BerthConfig.ukc``) also judges its under-keel clearance
(``criteria.ukc``): one more machine, under the channel name ``ukc``, fed the same samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..motion.froude import length_factor, time_factor
from ..motion.series import DOFS, MotionSeries
from .errors import CriteriaError
from .machine import Acknowledgement, AlarmMachine, AlarmSettings, Transition
from .presets import Criterion
from .ukc import UKC_CHANNEL, UkcConfig, UkcJudge
from .windows import SlidingWindow

__all__ = ["BerthConfig", "BerthMonitor", "settings_on_input_clock"]

_DURATIONS = ("hold_s", "clear_hold_s", "no_data_timeout_s", "window_s", "ukc_window_s")


@dataclass(frozen=True)
class BerthConfig:
    """What a berth is judged by.

    Attributes
    ----------
    berth : str
        The berth's key (copied into every event).
    criteria : Mapping[str, Criterion]
        DOF -> criterion (``presets.berth_criteria``); DOFs without one are not judged.
    settings : AlarmSettings
        Warning fraction, holds, hysteresis, timeout, window (prototype seconds).
    scale : float
        N of a 1:N physical model; 1 for a full-size vessel.
    sample_period_s : float or None
        Nominal spacing of the samples on the input clock (e.g. 1/fps); None = estimate
        it from the samples (see ``windows``).
    ukc : UkcConfig or None
        The berth's UKC inputs and threshold (motions' scale); None = no UKC alarm.
    """

    berth: str
    criteria: Mapping[str, Criterion]
    settings: AlarmSettings = field(default_factory=AlarmSettings)
    scale: float = 1.0
    sample_period_s: float | None = None
    ukc: UkcConfig | None = None

    def __post_init__(self) -> None:
        length_factor(self.scale)  # raises ValueError with the reason for a bad scale
        for dof, crit in self.criteria.items():
            if crit.dof != dof:
                raise CriteriaError(f"criteria[{dof!r}] is a criterion of {crit.dof!r}")


def settings_on_input_clock(settings: AlarmSettings, scale: float) -> AlarmSettings:
    """``settings`` with every duration divided by sqrt(N): the same physics on a model's clock."""
    factor = time_factor(scale)
    return settings.replace(**{name: getattr(settings, name) / factor for name in _DURATIONS})


class BerthMonitor:
    """The windows and alarm machines of one berth.

    Parameters
    ----------
    config : BerthConfig
        Criteria, settings and scale.
    states : Mapping[str, str], optional
        DOF (or ``ukc``) -> last stored state, to resume after a restart (default:
        ``no_data``).

    ``machines`` maps each judged DOF, and ``ukc`` when the berth has UKC inputs, to its
    machine.
    """

    def __init__(self, config: BerthConfig, states: Mapping[str, str] | None = None) -> None:
        self.config = config
        clock = settings_on_input_clock(config.settings, config.scale)
        self._length = length_factor(config.scale)
        self._window = SlidingWindow(clock.window_s, len(DOFS), clock.min_coverage,
                                     config.sample_period_s)
        states = dict(states or {})
        unknown = set(states) - set(config.criteria) - ({UKC_CHANNEL} if config.ukc else set())
        if unknown:
            raise CriteriaError("states given for DOFs without a criterion: "
                                f"{', '.join(sorted(unknown))}")
        self.machines: dict[str, AlarmMachine] = {
            dof: AlarmMachine(config.berth, config.criteria[dof], clock, states.get(dof, "no_data"))
            for dof in DOFS if dof in config.criteria}
        self.ukc: UkcJudge | None = None
        if config.ukc is not None:
            self.ukc = UkcJudge(config.berth, config.ukc, clock, config.scale,
                                config.sample_period_s, states.get(UKC_CHANNEL, "no_data"))
            self.machines[UKC_CHANNEL] = self.ukc.machine

    @property
    def states(self) -> dict[str, str]:
        """DOF (and ``ukc``) -> current state."""
        return {dof: m.state for dof, m in self.machines.items()}

    def push(self, t_s: float, motions: np.ndarray | list[float]) -> list[Transition]:
        """One sample of the six motions at the input's scale; the transitions it causes.

        Parameters
        ----------
        t_s : float
            Sample time, seconds, increasing.
        motions : array_like (6,)
            surge, sway, heave [m], roll, pitch, yaw [deg]; NaN = not measured.
        """
        row = np.array(motions, dtype=float).reshape(-1)
        if row.shape[0] != len(DOFS):
            raise CriteriaError(f"a sample has {len(DOFS)} motions ({', '.join(DOFS)}), "
                                f"got {row.shape[0]}")
        events = []
        if self.ukc is not None:  # from the motions at the input's scale, like its inputs
            ukc_event = self.ukc.push(t_s, row)
        row[:3] *= self._length
        self._window.push(t_s, row)
        for dof, machine in self.machines.items():
            if dof == UKC_CHANNEL:
                continue
            k = DOFS.index(dof)
            value = self._window.statistic(machine.criterion.statistic, k)
            event = machine.update(t_s, value, measured=bool(np.isfinite(row[k])))
            if event is not None:
                events.append(event)
        if self.ukc is not None and ukc_event is not None:
            events.append(ukc_event)
        return events

    def tick(self, t_s: float) -> list[Transition]:
        """Time passes without a sample (a live source that stopped): ``no_data`` timeouts."""
        return [e for m in self.machines.values() if (e := m.tick(t_s)) is not None]

    def run(self, series: MotionSeries) -> list[Transition]:
        """Push every frame of ``series`` (frames whose status is not "ok" count as lost).

        Raises
        ------
        CriteriaError
            When the series is marked as prototype but the berth has a model scale.
        """
        marked = str(series.meta.get("scale", ""))
        if marked.startswith("prototype") and self.config.scale != 1:
            raise CriteriaError(f"series is already at prototype scale ({marked}); judging it "
                                f"as a 1:{self.config.scale:g} model would scale it twice")
        motions = np.where(series.ok[:, None], series.motions, np.nan)
        events = []
        for t, row in zip(series.t_s, motions):
            events.extend(self.push(float(t), row))
        return events

    def acknowledge(self, dof: str, by: str, note: str, at_s: float) -> Acknowledgement:
        """Acknowledge ``dof``'s (or ``ukc``'s) current state (``AlarmMachine.acknowledge``)."""
        if dof not in self.machines:
            raise CriteriaError(f"berth {self.config.berth} has no criterion for {dof!r}; "
                                f"judged: {', '.join(self.machines)}")
        return self.machines[dof].acknowledge(by, note, at_s)
