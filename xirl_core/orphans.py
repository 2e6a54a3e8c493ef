"""Worker processes that end with their parent: ``exit_with_parent`` in a pool's initializer.

A pool worker only stops when its parent tells it to (a shutdown's sentinel, a signal
from the driver). A parent killed at once (``kill -9``, the out-of-memory killer, a
crashed node agent) tells nobody: its workers are adopted by pid 1 and train on,
holding their run folders' locks, so the rerun of the same command is refused with
"another xirl ... is running". Two mechanisms, because neither covers everything:

- on Linux, ``prctl(PR_SET_PDEATHSIG)``: the kernel signals the worker the moment its
  parent dies, whatever killed it. It signals once per thread of the parent that
  exits while holding the worker (a dying process's threads hand their children to
  one another), so it sends ``DEATH_SIGNAL``, whose handler passes only the first on;
  two stop signals would make a training loop stop at once, without its checkpoint;
- everywhere, a watchdog thread that polls the parent's pid: where prctl does not
  exist it raises the alarm itself, and in every case it ends the process with
  ``os._exit`` ``grace_s`` after the parent is gone, should the handling of the stop
  (a training loop's checkpoint) never finish.

The worker then receives ``stop_signal`` once, through its own handler, so a running
training loop saves its checkpoint first (``xirl_core.stop_requests``) and a worker
without a handler just dies.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time

# How often the watchdog looks at its parent's pid: a second is nothing beside the
# minutes an orphan would otherwise run, and costs nothing.
POLL_S = 1.0
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
# A real-time signal, which nothing else sends (SIGHUP, say, comes from terminals, and
# nohup's "ignore it" must keep working).
DEATH_SIGNAL = signal.SIGRTMIN if hasattr(signal, "SIGRTMIN") else None
# The exit status of a worker the watchdog ended (its stop never finished).
ORPHAN_EXIT = 70

_parent_pid: int | None = None
_parent_died = False
_stop_signal = signal.SIGTERM


def exit_with_parent(stop_signal: int = signal.SIGTERM, grace_s: float = 10.0) -> None:
    """Make this process (a pool worker, called once in its initializer, in its main
    thread) receive ``stop_signal`` once when its parent dies, and exit at most
    ``grace_s`` seconds later."""
    global _parent_pid, _stop_signal
    parent = multiprocessing.parent_process()
    _parent_pid = parent.pid if parent is not None and parent.pid else os.getppid()
    _stop_signal = stop_signal
    armed = _set_death_signal()
    if armed and os.getppid() != _parent_pid:  # it died before prctl took effect
        _on_parent_death()
    threading.Thread(
        target=_watch, args=(not armed, grace_s), name="exit-with-parent", daemon=True
    ).start()


def parent_gone() -> bool:
    """Whether the parent that ``exit_with_parent`` recorded has died (or is dying);
    False in a process that never called it."""
    return _parent_died or (_parent_pid is not None and os.getppid() != _parent_pid)


def _on_parent_death(signum: int | None = None, frame: object = None) -> None:
    global _parent_died
    if _parent_died:  # the kernel's second notice, or the watchdog after it
        return
    _parent_died = True
    os.kill(os.getpid(), _stop_signal)


def _set_death_signal() -> bool:
    """Ask Linux for ``DEATH_SIGNAL`` at the parent's death; False where unavailable."""
    if DEATH_SIGNAL is None or not sys.platform.startswith("linux"):
        return False
    signal.signal(DEATH_SIGNAL, _on_parent_death)
    try:
        libc = ctypes.CDLL(None, use_errno=True)  # the C library Python itself runs on
        return libc.prctl(PR_SET_PDEATHSIG, int(DEATH_SIGNAL), 0, 0, 0) == 0
    except (OSError, AttributeError):  # a static build, or a libc without prctl
        return False


def _watch(alarm: bool, grace_s: float) -> None:
    while not parent_gone():
        time.sleep(POLL_S)
    if alarm:  # only without prctl, whose handler gave the alarm already
        _on_parent_death()
    time.sleep(grace_s)
    os._exit(ORPHAN_EXIT)
