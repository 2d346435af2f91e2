"""Alarms on the measured samples: live streams (:class:`LiveAlarms`) and recordings.

Live
----
The stream manager hands every batch of stored rows of a source to :meth:`LiveAlarms.push`
(after the rows are committed) and calls :meth:`LiveAlarms.tick` about once a second.
One :class:`~vesselmotion.criteria.BerthMonitor` per berth judges the rows (the vessel's
model scale respected: a 1:100 model's 10 mm is 1 m, its 1 minute 10 prototype minutes);
each transition is stored with its webhook deliveries in one transaction, then published
on the live channel (an ``alarm`` message) and handed to ``dispatch`` (the webhook task).

- A monitor starts from the last stored live state of each DOF (after a restart the
  machines resume; a restored state times out to ``no_data`` counting from the first
  sample), and re-reads the berth's criteria every ``refresh_s`` (a change rebuilds it,
  keeping the states).
- Under-keel clearance: a berth with UKC settings and a ``threshold_m`` (``berth_ukc``)
  also judges its UKC per sample (tide interpolated on the samples' clock) with a UKC
  machine (``criteria.ukc``); its transitions are stored, published and sent like the
  motions', with ``dof`` = ``ukc``. A change of the UKC settings rebuilds the monitor.
  A berth without them judges no UKC.
- ``no_data``: ticks run ``tick_lag_s`` behind the wall clock, since rows reach the
  database up to a batch interval after their capture; a row older than the monitor's
  last time (a tick or a sample) is not judged (counted in ``rows_skipped``). When a
  stream stops, its berth's monitor goes on ticking until every DOF is ``no_data``; when
  the stream moved to another process (lease lost) it is dropped at once.

Recordings
----------
:func:`evaluate_recording` judges a processed recording on its own time axis (seconds
into the video), once its job is done, and stores the transitions with origin
``recording`` (replacing any from an earlier run). They are not sent as webhooks and do
not change the berth's current state: they describe the past. A berth with UKC settings
has its recordings' UKC judged too (a tide levels series must then be on the recording's
clock, seconds into the video, or its samples have no UKC: use a constant tide).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from ..criteria import UKC_CHANNEL, BerthConfig, BerthMonitor, Transition, UkcConfig
from ..db.base import utcnow
from ..db.repositories import alarms as alarm_repo
from ..db.repositories import samples as sample_repo
from ..db.repositories import sources as source_repo
from ..db.repositories import vessels as vessel_repo
from ..db.session import session_scope
from ..errors import VesselMotionError
from ..live.channel import LiveChannel
from ..live.messages import alarm_message
from . import alarm_store
from .alarm_store import BerthSetup, EventWhere, StoredEvent

__all__ = ["AlarmOptions", "LiveAlarms", "live_alarms", "evaluate_recording",
           "evaluate_recording_logged"]

log = logging.getLogger(__name__)

Dispatch = Callable[[Sequence[int]], None]
_MOTIONS = slice(2, 8)  # surge..yaw in a sample row (stream_parts.SAMPLE_FIELDS)


@dataclass(frozen=True)
class AlarmOptions:
    """How live alarms run.

    Attributes
    ----------
    public_url : str
        Base of the dashboard links in webhook payloads.
    dispatch : callable or None
        ``dispatch(delivery_ids)`` after commit (queue the webhook task); None = leave
        them to the workers' sweep.
    tick_lag_s : float
        How far behind the wall clock ticks run, seconds.
    refresh_s : float
        How often a monitor re-reads its berth's criteria, seconds.
    """

    public_url: str = "http://127.0.0.1:8000"
    dispatch: Dispatch | None = None
    tick_lag_s: float = 5.0
    refresh_s: float = 5.0


@dataclass(frozen=True)
class _Judge:
    """What a berth's monitor was built from (a change of criteria, settings, scale or UKC
    inputs rebuilds the monitor)."""

    setup: BerthSetup
    scale: float
    sample_period_s: float | None
    vessel_name: str | None
    ukc: UkcConfig | None = None

    @property
    def channels(self) -> set[str]:
        """What is judged: the DOFs with a criterion, and ``ukc`` with UKC inputs."""
        return set(self.setup.criteria) | ({UKC_CHANNEL} if self.ukc is not None else set())

    def judged(self) -> str:
        return ", ".join([*self.setup.criteria, *([UKC_CHANNEL] if self.ukc else [])]) or "no DOF"


class _Berth:
    """The monitor of one berth and the sources feeding it."""

    def __init__(self, judge: _Judge, states: dict[str, str], source_id: int) -> None:
        self.judge = judge
        self.monitor = BerthMonitor(_config(judge), states)
        self.source_id = source_id
        self.sources = {source_id}
        self.last_t_s: float | None = None
        self.refreshed_s = time.monotonic()


def _config(judge: _Judge) -> BerthConfig:
    return BerthConfig(judge.setup.key, judge.setup.criteria, judge.setup.settings,
                       judge.scale, judge.sample_period_s, judge.ukc)


def _judge(session: Session, berth_id: int, source_id: int) -> _Judge | None:
    setup = alarm_store.berth_setup(session, berth_id)
    source = source_repo.get_source(session, source_id)
    if setup is None or source is None:
        return None
    vessel = vessel_repo.get_vessel(session, source.vessel_id)
    period = 1.0 / source.fps if source.fps else None
    return _Judge(setup, float(vessel.scale) if vessel else 1.0, period,
                  vessel.name if vessel else None, alarm_store.ukc_config(session, berth_id))


class LiveAlarms:
    """The live berths' monitors of one process (see the module docstring). Thread-safe.

    Parameters
    ----------
    sessions : sessionmaker
    channel : LiveChannel
        Where ``alarm`` messages go.
    options : AlarmOptions
    """

    def __init__(self, sessions: sessionmaker[Session], channel: LiveChannel,
                 options: AlarmOptions = AlarmOptions()) -> None:
        self._sessions, self._channel, self.options = sessions, channel, options
        self._berths: dict[int, _Berth] = {}
        self._stopped: set[int] = set()  # berths whose streams stopped: ticking to no_data
        self._lock = threading.Lock()
        self.rows_skipped = 0

    @property
    def berths(self) -> list[int]:
        """Ids of the berths judged here now."""
        return sorted(self._berths)

    def states(self, berth_id: int) -> dict[str, str]:
        """DOF -> state of a berth judged here (empty when it is not)."""
        with self._lock:
            berth = self._berths.get(berth_id)
            return berth.monitor.states if berth is not None else {}

    def push(self, source_id: int, berth_id: int,
             rows: Sequence[Sequence[Any]]) -> list[StoredEvent]:
        """Judge stored rows ``(frame, t_s, surge..yaw, ...)`` of a live source; the events."""
        with self._lock:
            berth = self._berth(berth_id, source_id)
            if berth is None:
                return []
            transitions = []
            for row in sorted(rows, key=lambda r: float(r[1])):
                t_s = float(row[1])
                if berth.last_t_s is not None and t_s <= berth.last_t_s:
                    self.rows_skipped += 1
                    continue
                motions = np.array([np.nan if v is None else v for v in row[_MOTIONS]], dtype=float)
                transitions.extend(berth.monitor.push(t_s, motions))
                berth.last_t_s = t_s
            berth.source_id = source_id
            return self._store(berth, transitions)

    def tick(self, now_s: float | None = None) -> list[StoredEvent]:
        """Time passes (``now_s`` POSIX seconds, default the clock): timeouts, criteria changes."""
        t_s = (time.time() if now_s is None else now_s) - self.options.tick_lag_s
        events: list[StoredEvent] = []
        with self._lock:
            for berth_id, berth in list(self._berths.items()):
                self._maybe_refresh(berth_id, berth)
                if berth.last_t_s is None or t_s <= berth.last_t_s:
                    continue
                berth.last_t_s = t_s
                events.extend(self._store(berth, berth.monitor.tick(t_s)))
                if berth_id in self._stopped and set(berth.monitor.states.values()) <= {"no_data"}:
                    del self._berths[berth_id]
                    self._stopped.discard(berth_id)
        return events

    def source_stopped(self, source_id: int, moved: bool = False) -> None:
        """A stream stopped here: its berth ticks on to ``no_data``, or, when the stream
        ``moved`` to another process, is dropped at once."""
        with self._lock:
            for berth_id, berth in list(self._berths.items()):
                berth.sources.discard(source_id)
                if berth.sources:
                    continue
                if moved:
                    del self._berths[berth_id]
                else:
                    self._stopped.add(berth_id)

    def _berth(self, berth_id: int, source_id: int) -> _Berth | None:
        berth = self._berths.get(berth_id)
        if berth is not None:
            berth.sources.add(source_id)
            self._stopped.discard(berth_id)
            return berth
        with session_scope(self._sessions) as session:
            judge = _judge(session, berth_id, source_id)
            if judge is None:
                return None
            states = alarm_store.resume_states(session, judge.setup, judge.ukc is not None)
        berth = self._berths[berth_id] = _Berth(judge, states, source_id)
        log.info("berth %d: alarms judged on %s (resumed: %s)", berth_id, judge.judged(),
                 states or "nothing stored")
        return berth

    def _maybe_refresh(self, berth_id: int, berth: _Berth) -> None:
        if time.monotonic() - berth.refreshed_s < self.options.refresh_s:
            return
        berth.refreshed_s = time.monotonic()
        with session_scope(self._sessions) as session:
            judge = _judge(session, berth_id, berth.source_id)
        # The stream's nominal rate is stored after its first connection: not a reason to
        # start the window again.
        if judge is None or (judge.setup, judge.scale, judge.ukc) == (
                berth.judge.setup, berth.judge.scale, berth.judge.ukc):
            return
        states = {d: s for d, s in berth.monitor.states.items() if d in judge.channels}
        rebuilt = _Berth(judge, states, berth.source_id)
        rebuilt.sources, rebuilt.last_t_s = berth.sources, berth.last_t_s
        self._berths[berth_id] = rebuilt
        log.info("berth %d: criteria changed; alarms now judged on %s", berth_id, judge.judged())

    def _store(self, berth: _Berth, transitions: list[Transition]) -> list[StoredEvent]:
        if not transitions:
            return []
        where = EventWhere("live", berth.source_id, berth.judge.vessel_name, None,
                           self.options.public_url)
        with session_scope(self._sessions) as session:
            stored = alarm_store.store_transitions(session, berth.judge.setup, transitions,
                                                   where, utcnow())
        self._announce(stored)
        return stored

    def _announce(self, stored: list[StoredEvent]) -> None:
        for item in stored:
            try:
                self._channel.publish(item.event.berth_id, alarm_message(item.event))
            except Exception as err:  # noqa: BLE001 - stored; the channel is best effort
                log.warning("alarm event %d not published: %s", item.event.id, err)
        ids = [i for item in stored for i in item.delivery_ids]
        if ids and self.options.dispatch is not None:
            try:
                self.options.dispatch(ids)
            except Exception as err:  # noqa: BLE001 - the workers' sweep sends them anyway
                log.warning("webhook deliveries %s not queued (the sweep will): %s", ids, err)


def live_alarms(sessions: sessionmaker[Session], channel: LiveChannel, settings: Any,
                celery_app: Any | None = None) -> LiveAlarms:
    """The live alarms of a stream process: links to ``settings.public_url``; deliveries
    queued on ``celery_app`` (or, without one, left to the workers' sweep)."""
    if celery_app is None:
        return LiveAlarms(sessions, channel, AlarmOptions(settings.public_url))
    from .webhooks import queue_deliveries

    def dispatch(ids: Sequence[int]) -> None:
        queue_deliveries(celery_app, ids)

    return LiveAlarms(sessions, channel, AlarmOptions(settings.public_url, dispatch))


def evaluate_recording(sessions: sessionmaker[Session], source_id: int) -> int:
    """Judge a processed recording against its berth's criteria; how many events were stored.

    Transitions are on the recording's clock (``t_s`` = seconds into the video; ``at`` =
    the upload time plus ``t_s``) and replace those of an earlier evaluation.

    Raises
    ------
    LookupError
        When the source does not exist.
    """
    with session_scope(sessions) as session:
        source = source_repo.get_source(session, source_id)
        if source is None:
            raise LookupError(f"source {source_id} does not exist")
        judge = _judge(session, source.berth_id, source_id)
        assert judge is not None
        origin_utc = source.created_at
        series = sample_repo.samples_in_range(session, source_id)
    transitions = BerthMonitor(_config(judge)).run(series) if judge.channels else []
    where = EventWhere("recording", source_id, judge.vessel_name, origin_utc, "")
    with session_scope(sessions) as session:
        alarm_repo.delete_source_events(session, source_id)
        stored = alarm_store.store_transitions(session, judge.setup, transitions, where, utcnow())
    log.info("recording %d: %d alarm transition(s) on %s", source_id, len(stored), judge.judged())
    return len(stored)


def evaluate_recording_logged(sessions: sessionmaker[Session], source_id: int) -> None:
    """:func:`evaluate_recording`, logging instead of raising (a job's end must not fail on it)."""
    try:
        evaluate_recording(sessions, source_id)
    except (VesselMotionError, LookupError, ValueError) as err:
        log.error("recording %d: alarms not evaluated: %s", source_id, err)
    except Exception:  # noqa: BLE001 - the job itself is done; say so and go on
        log.exception("recording %d: alarms not evaluated", source_id)
