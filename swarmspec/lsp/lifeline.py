"""A save-time check's process ends with the server, however the server ends.

A check runs for seconds to minutes, and a server that is killed (SIGKILL, a crash) cannot
stop it: multiprocessing's `daemon` flag acts only when the parent exits normally, and a
check outlived its SIGKILLed server by about 30 s. The child holds on in two ways, each
enough on its own:

- a *lifeline*, everywhere: a pipe whose writing end only the server holds (and never
  writes to). A thread of the child waits on the reading end and ends the process when the
  pipe reaches its end, which it does as soon as the server is gone, whatever killed it;
- on Linux, `prctl(PR_SET_PDEATHSIG, SIGKILL)`: the kernel kills the child when its parent
  dies, even in the middle of a long call that holds the interpreter. The parent is the fork
  server, which exits as soon as the server's end of its own pipe closes.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
from multiprocessing.connection import Connection

ORPHANED = 3
"""The exit status of a child that ended because its server was gone."""

_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def hold(lifeline: Connection, *, kill_with_parent: bool) -> None:
    """In the child, first thing: end the process when the server is gone.
    `kill_with_parent` asks the kernel to kill it with its parent too (only right when the
    parent is a process that lives as long as the server, such as the fork server)."""
    if kill_with_parent and sys.platform == "linux":
        _kill_with_parent()
    threading.Thread(target=_watch, args=(lifeline,), name="lifeline", daemon=True).start()


def _watch(lifeline: Connection) -> None:
    """Wait for the end of the pipe (nothing is ever sent on it), then end the process."""
    try:
        lifeline.poll(None)
    except (OSError, EOFError):
        pass
    os._exit(ORPHANED)  # at once: the outcome has no one left to read it


def _kill_with_parent() -> None:
    parent = os.getppid()
    libc = ctypes.CDLL(None, use_errno=True)  # the running program, libc included
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        return  # the lifeline is still there
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(ORPHANED)
