"""``python -m vesselmotion.workers.guard PARENT_PID COMMAND...``: run COMMAND so that it
gets SIGTERM when the process that started it dies (Linux ``PR_SET_PDEATHSIG``).

The death signal is set here, in a fresh interpreter that then ``exec``s COMMAND (the
setting survives exec), rather than in a ``preexec_fn``: code run between fork and exec
in a multi-threaded parent such as the API server can deadlock on a lock another thread
held at fork time.
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def main(argv: list[str]) -> None:
    """Set the death signal, make sure the parent is still alive, exec the command."""
    parent, command = int(argv[0]), argv[1:]
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass  # not Linux: the supervisor's own stop() is the only clean-up
    if os.getppid() != parent:
        sys.exit(0)  # the parent died before the signal was armed: nothing to serve
    os.execvp(command[0], command)


if __name__ == "__main__":
    main(sys.argv[1:])
