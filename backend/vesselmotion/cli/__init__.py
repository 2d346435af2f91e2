"""The ``vesselmotion`` command line.

Each sub-command lives in its own module and is registered here. Errors of the project's
typed kinds are printed as one line and give exit status 2.
"""

from __future__ import annotations

import sys

import click

from ..errors import VesselMotionError


class _Group(click.Group):
    def invoke(self, ctx):  # noqa: D401 - click hook
        try:
            return super().invoke(ctx)
        except VesselMotionError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(2)


@click.group(cls=_Group)
@click.version_option(package_name="vesselmotion")
def main() -> None:
    """VesselMotion: six motions of a moored vessel from one remote camera."""


# Sub-commands (one module each).
from . import serve as _serve  # noqa: E402,F401
from . import calibrate as _calibrate  # noqa: E402,F401
from . import process as _process  # noqa: E402,F401
from . import bench as _bench  # noqa: E402,F401
from . import synth as _synth  # noqa: E402,F401
from . import streams as _streams  # noqa: E402,F401
from . import users as _users  # noqa: E402,F401
from . import demo as _demo  # noqa: E402,F401
from . import analysis as _analysis  # noqa: E402,F401
