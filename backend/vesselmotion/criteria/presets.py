"""Motion criteria: the PIANC presets (ship type x cargo handling) and per-berth overrides.

The presets come from ``pianc_criteria.csv`` beside this module (a copy of the project's
shared table). Its header says how to read it, and this module does exactly that:

- a row whose ``statistic`` is ``peak_to_peak`` gives peak-to-peak limits for every DOF
  **except sway, which is zero-to-peak** (PIANC 1995);
- the PIANC (2012) container row gives ``significant_amplitude`` limits (surge, sway);
- an empty cell means "no criterion" for that DOF.

Limits are prototype values: metres for surge, sway, heave; degrees for roll, pitch, yaw.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType

from ..analysis.statistics import STATISTIC_NAMES
from ..errors import FormatError
from ..motion.series import DOF_UNITS, DOFS
from .errors import CriteriaError

__all__ = ["Criterion", "Preset", "DOF_COLUMNS", "PRESETS_FILE", "load_presets", "find_preset",
           "berth_criteria"]

DOF_COLUMNS: Mapping[str, str] = MappingProxyType({
    "surge": "surge_m", "sway": "sway_m", "heave": "heave_m",
    "roll": "roll_deg", "pitch": "pitch_deg", "yaw": "yaw_deg"})
"""CSV column of each DOF's limit (the unit is in the name)."""

PRESETS_FILE = "pianc_criteria.csv"
_COLUMNS = ("ship_type", "handling", "statistic", *DOF_COLUMNS.values())


@dataclass(frozen=True)
class Criterion:
    """A limit on one DOF's windowed statistic.

    Attributes
    ----------
    dof : str
        One of surge, sway, heave, roll, pitch, yaw.
    limit : float
        Prototype value at which the alarm is raised (m or deg, see ``unit``), > 0.
    statistic : str
        One of ``vesselmotion.analysis.statistics.STATISTIC_NAMES``.
    """

    dof: str
    limit: float
    statistic: str

    def __post_init__(self) -> None:
        if self.dof not in DOFS:
            raise CriteriaError(f"criterion dof must be one of {', '.join(DOFS)}, got {self.dof!r}")
        if self.statistic not in STATISTIC_NAMES:
            raise CriteriaError(f"criterion statistic for {self.dof} must be one of "
                                f"{', '.join(STATISTIC_NAMES)}, got {self.statistic!r}")
        limit = float(self.limit)
        if not (math.isfinite(limit) and limit > 0):
            raise CriteriaError(f"criterion limit for {self.dof} must be a finite number > 0 "
                                f"({DOF_UNITS[self.dof]}), got {self.limit!r}")
        object.__setattr__(self, "limit", limit)

    @property
    def unit(self) -> str:
        """``"m"`` or ``"deg"``."""
        return DOF_UNITS[self.dof]


def _dof_statistic(row_statistic: str, dof: str) -> str:
    # The table's header: "Values are peak-to-peak, except sway, which is zero-to-peak."
    if row_statistic == "peak_to_peak" and dof == "sway":
        return "zero_to_peak"
    return row_statistic


@dataclass(frozen=True)
class Preset:
    """One row of the table: the criteria of a ship type under one way of handling cargo.

    Attributes
    ----------
    ship_type, handling : str
        As in the table (``handling`` is ``"-"`` where the table gives none).
    row_statistic : str
        The row's ``statistic`` column; :meth:`statistic_for` gives each DOF's.
    criteria : Mapping[str, Criterion]
        DOF -> criterion, only for the DOFs the row gives a value for.
    """

    ship_type: str
    handling: str
    row_statistic: str
    criteria: Mapping[str, Criterion] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "criteria", MappingProxyType(dict(self.criteria)))

    @property
    def key(self) -> str:
        """``"<ship type> / <handling>"``, unique in the table."""
        return f"{self.ship_type} / {self.handling}"

    def statistic_for(self, dof: str) -> str:
        """The statistic this row's values of ``dof`` are expressed in."""
        return _dof_statistic(self.row_statistic, dof)


def _cell_limit(source: str, line: int, column: str, text: str) -> float | None:
    text = text.strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise FormatError(source, f"line {line}.{column}", f"a number > 0 or empty, got {text!r}")
    return value


def _preset_from_row(source: str, line: int, row: dict[str, str]) -> Preset:
    statistic = row["statistic"].strip()
    if statistic not in STATISTIC_NAMES:
        raise FormatError(source, f"line {line}.statistic",
                          f"one of {', '.join(STATISTIC_NAMES)}, got {statistic!r}")
    criteria = {}
    for dof, column in DOF_COLUMNS.items():
        limit = _cell_limit(source, line, column, row[column] or "")
        if limit is not None:
            criteria[dof] = Criterion(dof, limit, _dof_statistic(statistic, dof))
    return Preset(row["ship_type"].strip(), row["handling"].strip(), statistic, criteria)


def _read_text(path: Path | None) -> tuple[str, str]:
    if path is None:
        return PRESETS_FILE, resources.files(__package__).joinpath(PRESETS_FILE).read_text("utf-8")
    return str(path), Path(path).read_text("utf-8")


def load_presets(path: Path | None = None) -> tuple[Preset, ...]:
    """The presets of the packaged table, or of a table of the same layout at ``path``.

    Lines starting with ``#`` are comments. Columns: ship_type, handling, statistic,
    surge_m, sway_m, heave_m, yaw_deg, pitch_deg, roll_deg (any order).

    Raises
    ------
    FormatError
        A missing column, an unknown statistic, a value that is not a number > 0, or two
        rows with the same ship type and handling.
    """
    source, text = _read_text(path)
    lines = [(n, ln) for n, ln in enumerate(text.splitlines(), 1)
             if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(io.StringIO("\n".join(ln for _, ln in lines)))
    missing = [c for c in _COLUMNS if c not in (reader.fieldnames or ())]
    if missing:
        raise FormatError(source, "header",
                          f"columns {', '.join(_COLUMNS)}; missing {', '.join(missing)}")
    presets: dict[str, Preset] = {}
    for (line, _), row in zip(lines[1:], reader):
        preset = _preset_from_row(source, line, row)
        if preset.key in presets:
            raise FormatError(source, f"line {line}", f"one row per ship type and handling; "
                              f"{preset.key!r} appears twice")
        presets[preset.key] = preset
    return tuple(presets.values())


def find_preset(ship_type: str, handling: str, presets: tuple[Preset, ...] | None = None) -> Preset:
    """The preset of ``ship_type`` and ``handling`` (exact, case-insensitive).

    Raises
    ------
    CriteriaError
        When there is none; the message lists the handlings known for that ship type (or
        the ship types when the type is unknown).
    """
    presets = load_presets() if presets is None else presets
    wanted = (ship_type.strip().lower(), handling.strip().lower())
    for preset in presets:
        if (preset.ship_type.lower(), preset.handling.lower()) == wanted:
            return preset
    same_type = [p.handling for p in presets if p.ship_type.lower() == wanted[0]]
    if same_type:
        raise CriteriaError(f"no preset for {ship_type!r} with handling {handling!r}; "
                            f"known handlings: {'; '.join(same_type)}")
    types = sorted({p.ship_type for p in presets})
    raise CriteriaError(f"no preset for ship type {ship_type!r}; known: {'; '.join(types)}")


Override = float | None | Mapping[str, object]


def _overridden(dof: str, base: Criterion | None, default_statistic: str,
                override: Override) -> Criterion | None:
    if override is None:
        return None
    if isinstance(override, Mapping):
        unknown = set(override) - {"limit", "statistic"}
        if unknown:
            raise CriteriaError(f"override of {dof} may set 'limit' and 'statistic', "
                                f"not {', '.join(sorted(unknown))}")
        limit = override.get("limit", base.limit if base else None)
        statistic = override.get("statistic", base.statistic if base else default_statistic)
        if limit is None:
            raise CriteriaError(f"override of {dof} needs a 'limit': the preset has no {dof} criterion")
        return Criterion(dof, limit, str(statistic))
    if isinstance(override, bool) or not isinstance(override, (int, float)):
        raise CriteriaError(f"override of {dof} must be a number, null or "
                            f"{{'limit': ..., 'statistic': ...}}, got {override!r}")
    return Criterion(dof, float(override), base.statistic if base else default_statistic)


def berth_criteria(preset: Preset | None,
                   overrides: Mapping[str, Override] | None = None) -> Mapping[str, Criterion]:
    """A berth's criteria: ``preset``'s, with any value replaced by ``overrides``.

    Parameters
    ----------
    preset : Preset or None
        The preset the berth picked; None starts from no criteria at all.
    overrides : Mapping[str, float | None | Mapping], optional
        Per DOF: a number replaces the limit (prototype m or deg) and keeps the statistic
        (for a DOF the preset leaves empty: the statistic the preset's row uses for that
        DOF, ``peak_to_peak`` without a preset); ``None`` removes the criterion;
        ``{"limit": ..., "statistic": ...}`` replaces either or both.

    Returns
    -------
    Mapping[str, Criterion]
        DOF -> criterion, read-only, in the order surge, sway, heave, roll, pitch, yaw.

    Raises
    ------
    CriteriaError
        For an unknown DOF or statistic, or a limit that is not a number > 0.
    """
    overrides = dict(overrides or {})
    unknown = [d for d in overrides if d not in DOFS]
    if unknown:
        raise CriteriaError(f"overrides name unknown DOFs {', '.join(map(repr, unknown))}; "
                            f"use {', '.join(DOFS)}")
    out = {}
    for dof in DOFS:
        base = preset.criteria.get(dof) if preset else None
        default_statistic = preset.statistic_for(dof) if preset else "peak_to_peak"
        crit = _overridden(dof, base, default_statistic, overrides[dof]) if dof in overrides else base
        if crit is not None:
            out[dof] = crit
    return MappingProxyType(out)
