"""Typed errors shared by every layer.

Each error says what was wrong and, where it can, what to do. The CLI prints ``str(err)`` as
one line and exits non-zero; the API turns them into 4xx bodies with the same words.
"""

from __future__ import annotations


class VesselMotionError(Exception):
    """Base class of every error this project raises on purpose."""


class FormatError(VesselMotionError, ValueError):
    """A file (camera.json, vessel.json, seed.json, motions CSV...) is malformed.

    Parameters
    ----------
    source : str
        The file name (or "<upload>") that was being read.
    field : str
        Dotted path of the offending field, e.g. ``targets[1].size``; "" for the whole file.
    expected : str
        What was expected there, in words.
    """

    def __init__(self, source: str, field: str, expected: str) -> None:
        self.source = source
        self.field = field
        self.expected = expected
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {expected}")


class CalibrationError(VesselMotionError):
    """Camera calibration could not be done (no board found, too few views...)."""


class VideoOpenError(VesselMotionError):
    """A video file, image folder or stream could not be opened or decoded at all."""


class PoseError(VesselMotionError):
    """A pose could not be estimated (too few points, degenerate configuration...)."""


class TrackingError(VesselMotionError):
    """A target could not be tracked or its seed is unusable."""
