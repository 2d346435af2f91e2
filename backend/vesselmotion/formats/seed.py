"""seed.json <-> :class:`Seed`: where each target's points are in one frame.

``{"frame": 0, "targets": {"cube_fwd": {"-x-y+z": [1116.2, 547.0], ...}}}`` — raw image
pixels (x right, y down, origin at the centre of the top-left pixel). A hidden point is
simply absent; a seed must locate at least one point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FormatError
from ..targets import Vessel
from ._fields import (
    expect_int,
    expect_mapping,
    expect_vector,
    join,
    load_json_file,
    require,
    write_json_file,
)

__all__ = ["Seed", "read_seed", "seed_from_dict", "seed_to_dict", "write_seed_json"]


@dataclass(frozen=True)
class Seed:
    """Operator-given image positions of target points in one frame.

    Attributes
    ----------
    frame : int
        Frame index (>= 0) the positions belong to.
    targets : dict of str -> dict of str -> ndarray (2,)
        target name -> point name -> (x, y) in raw pixels.
    """

    frame: int
    targets: dict[str, dict[str, np.ndarray]]

    def __post_init__(self) -> None:
        if int(self.frame) != self.frame or self.frame < 0:
            raise ValueError(f"frame must be an integer >= 0, got {self.frame!r}")
        clean: dict[str, dict[str, np.ndarray]] = {}
        for tname, pts in self.targets.items():
            clean[str(tname)] = {}
            for pname, xy in pts.items():
                a = np.array(xy, dtype=float).reshape(-1)
                if a.shape != (2,) or not np.all(np.isfinite(a)):
                    raise ValueError(f"seed point {tname}.{pname} must be 2 finite numbers, got {xy!r}")
                a.setflags(write=False)
                clean[str(tname)][str(pname)] = a
        if not any(clean.values()):
            raise ValueError("a seed must locate at least one point; pass no seed instead")
        object.__setattr__(self, "frame", int(self.frame))
        object.__setattr__(self, "targets", clean)

    @property
    def n_points(self) -> int:
        """Number of seeded points over all targets."""
        return sum(len(p) for p in self.targets.values())

    def xy_px(self, target: str) -> dict[str, np.ndarray]:
        """The seeded points of one target ({} when the target is not seeded)."""
        return self.targets.get(target, {})


def seed_from_dict(d, source: str = "<seed>", vessel: Vessel | None = None) -> Seed:
    """Validate a parsed seed.json object.

    Parameters
    ----------
    d : mapping
        Parsed JSON.
    source : str
        Name used in error messages.
    vessel : Vessel, optional
        When given, target and point names must be the vessel's; an unknown name is
        refused with the list of valid ones.
    """
    d = expect_mapping(d, source, "")
    frame = expect_int(require(d, "frame", source), source, "frame", minimum=0)
    raw = expect_mapping(require(d, "targets", source), source, "targets")
    targets: dict[str, dict[str, np.ndarray]] = {}
    for tname, pts in raw.items():
        field = join("targets", tname)
        known = _known_points(vessel, tname, source, field)
        pts = expect_mapping(pts, source, field)
        targets[tname] = {}
        for pname, xy in pts.items():
            if known is not None and pname not in known:
                raise FormatError(source, join(field, pname),
                                  f"a point of target {tname!r} ({', '.join(known)}); {pname!r} is unknown")
            targets[tname][pname] = expect_vector(xy, source, join(field, pname), 2)
    if not any(targets.values()):
        raise FormatError(source, "targets", "at least one point (this seed locates nothing)")
    return Seed(frame=frame, targets=targets)


def _known_points(vessel: Vessel | None, tname: str, source: str, field: str) -> tuple[str, ...] | None:
    if vessel is None:
        return None
    names = [t.name for t in vessel.targets]
    if tname not in names:
        raise FormatError(source, field, f"a target of vessel {vessel.name!r} ({', '.join(names)}); "
                                         f"{tname!r} is unknown")
    return vessel.target(tname).point_names


def read_seed(path, vessel: Vessel | None = None) -> Seed:
    """Read seed.json (see :func:`seed_from_dict` for the checks)."""
    d, source = load_json_file(path)
    return seed_from_dict(d, source, vessel)


def seed_to_dict(seed: Seed) -> dict:
    """The seed.json object of a seed."""
    return {
        "frame": int(seed.frame),
        "targets": {t: {p: [float(xy[0]), float(xy[1])] for p, xy in pts.items()}
                    for t, pts in seed.targets.items()},
    }


def write_seed_json(path, seed: Seed) -> None:
    """Write seed.json (atomically)."""
    write_json_file(path, seed_to_dict(seed))
