"""No orphans: a process the launcher or a study started ends when the process that started it dies (a launcher
killed with SIGKILL, a study worker lost), instead of running on with nobody to stop it."""
from __future__ import annotations

import contextlib
import ctypes
import os
import signal

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int | None = None) -> bool:
    """Ask Linux for SIGTERM when the process that started this one dies; False if it has died already."""
    parent = os.getppid() if parent is None else parent
    with contextlib.suppress(OSError, AttributeError):  # Linux only: elsewhere an orphan runs on
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    return os.getppid() == parent
