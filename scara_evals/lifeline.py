"""Worker processes that end with the command that started them, however it ends (SIGKILL included; issue 28).

Linux's ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks the kernel to kill a process when its parent dies. The pool's
forkserver imports :mod:`scara_evals.lifeline_preload` when it starts (``set_forkserver_preload``), which calls
:func:`die_with_parent`, so it dies with the command; each
worker, forked by the forkserver, sets the same in its initializer, so it dies with the forkserver. No process of
the pool outlives the command, and none holds its output pipe open. Elsewhere (no prctl) nothing is set.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1  #: <linux/prctl.h>


def die_with_parent() -> bool:
    """Have the kernel SIGKILL this process when its parent dies; then, if the parent is already gone (it died
    before the call), exit. True where the kernel does it (Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if os.getppid() == 1:  # orphaned already: the parent died between the fork and the prctl
        os._exit(1)
    return True
