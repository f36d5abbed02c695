"""A child process bound to its parent's life (Linux ``PR_SET_PDEATHSIG``): it is sent a signal
when its parent ends, however the parent ended (a SIGKILL included), so that nothing the parent
started runs on without it. The solver's children and the launch's node processes use it."""

from __future__ import annotations

import ctypes
import os
import sys

PR_SET_PDEATHSIG = 1  # prctl(2)


def die_with_parent(parent: int, signum: int) -> bool:
    """Have ``signum`` sent to this process when its parent ends (Linux; elsewhere nothing). False
    when the parent ``parent`` (its pid; 0: not known) has ended already: it may end before the
    call takes effect, and this process is then another's child."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, int(signum))
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
    return not parent or os.getppid() == parent
