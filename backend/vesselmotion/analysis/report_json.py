"""The analyses as JSON-ready dicts: the CLI's ``--json`` output and the API's bodies are these.

Units: SI as in the motions file (m, deg, s, Hz); NaN and infinity become ``None``.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from .compare import Comparison
from .repeatability import Repeatability
from .ukc import UkcResult
from .verification_report import VerificationRow, verification_summary

__all__ = ["clean", "comparison_to_dict", "repeatability_to_dict", "verification_to_dict", "ukc_to_dict"]


def clean(value):
    """Recursively: non-finite floats -> None, tuples -> lists, numpy scalars -> Python."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def comparison_to_dict(cmp: Comparison) -> dict:
    """``{"clock": {...}, "band_scale", "notes", "dofs": {dof: {metrics..., "bands": [...]}}}``."""
    return clean({"clock": cmp.clock.to_dict(), "band_scale": cmp.band_scale, "n_common": int(cmp.t_s.size),
                  "notes": list(cmp.notes), "dofs": {d: asdict(c) for d, c in cmp.dofs.items()}})


def repeatability_to_dict(result: Repeatability, labels: list[str] | None = None) -> dict:
    out = result.to_dict()
    if labels is not None:
        out["runs"] = list(labels)
    return clean(out)


def verification_to_dict(rows: list[VerificationRow], scale: float | None, criterion_m: float) -> dict:
    return clean({"scale": scale, "criterion_prototype_m": criterion_m,
                  "rows": [asdict(r) for r in rows], "summary": verification_summary(rows)})


def ukc_to_dict(result: UkcResult, threshold_m: float | None = None) -> dict:
    low = result.minimum()
    out = {"n": int(result.t_s.size),
           "min_ukc_m": None if low is None else low[0], "min_at_t_s": None if low is None else low[1],
           "min_corner": None if low is None else low[2],
           "max_sinkage_m": float(np.nanmax(result.sinkage_m)) if np.any(np.isfinite(result.sinkage_m)) else None,
           "threshold_m": threshold_m}
    if threshold_m is not None:
        out["fraction_below_threshold"] = result.fraction_below(threshold_m)
    return clean(out)

