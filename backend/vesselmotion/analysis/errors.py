"""The analysis layer's typed error."""

from __future__ import annotations

from ..errors import VesselMotionError

__all__ = ["AnalysisError"]


class AnalysisError(VesselMotionError):
    """An analysis cannot be done on the data given (too short, no overlap, no motion...).

    The message says what was missing and what to do; the CLI prints it as one line (exit
    status 2) and the API returns it as a 422 body.
    """
