"""The typed error of the criteria package."""

from __future__ import annotations

from ..errors import VesselMotionError

__all__ = ["CriteriaError"]


class CriteriaError(VesselMotionError, ValueError):
    """A criterion, preset, override or alarm input is invalid; the message says how to fix it."""
