"""Child processes that die with their parent (pool workers, background compilations)."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PARENT_WATCH_INTERVAL = 1.0  # [s] between two looks of a pool worker's watchdog at its parent
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent: int) -> None:
    """Initializer of a pool worker: exit when process ``parent`` (the one that started it) dies.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``; it fires
    when the parent's *thread* that started the worker ends, which in :func:`run_chains` outlives the
    pool). Everywhere a daemon thread also polls ``os.getppid()`` (the worker is re-parented when its
    parent dies) and exits the process; it also covers a parent that died before the prctl call.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # no prctl: the watchdog alone
    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="ernie-rws parent watchdog", daemon=True).start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_WATCH_INTERVAL)
    os._exit(1)  # no cleanup to wait for: every store write is atomic
