"""Child processes that end with their parent (Linux): a batch worker or the chunk process
whose parent is killed (SIGKILL, out of memory) must not live on as an orphan; and whether the
process that left a lock or a temporary file is still alive."""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to send SIGTERM to this process when its parent ends (prctl
    PR_SET_PDEATHSIG; Linux only, elsewhere nothing), and end now if ``parent_pid`` has
    already gone."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(143)


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists: signal 0 reaches it, or it is someone else's
    (permission refused), or the number cannot be asked about (too large for the kernel),
    which callers treat as alive so as to leave its files alone."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True
