"""Stop a training loop at its next step, after a checkpoint, on SIGINT or SIGTERM.

Without this, a scheduler's pre-emption (SLURM sends SIGTERM and waits its KillWait,
30 s by default, before SIGKILL), a ``kill``, a sweep driver stopping its workers or a
Ctrl-C loses everything since the last periodic checkpoint: up to ``checkpoint_every``
RL steps or pretraining iterations, minutes on a slow CPU (a LIFS pretraining's 250
iterations on the slow AMD, 12 minutes). Inside ``stop_requests()`` the first such
signal only raises a flag; the loop reads it between steps, where its state is whole,
saves, and raises ``KeyboardInterrupt``, the exception an immediate interrupt gives, so
callers handle both alike. The same signal again interrupts at once (the user means
it); a different one is only noted, since a Ctrl-C in a terminal reaches a sweep's
workers and then their driver's SIGTERM follows.

Only the main thread can set signal handlers: elsewhere, and for a signal the process
ignores (or that a handler outside Python holds), nothing is changed and the flag never
rises for it.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """Whether a stop was asked for, and by which signal."""

    def __init__(self) -> None:
        self.signals: list[int] = []  # in the order they came

    @property
    def requested(self) -> bool:
        return bool(self.signals)

    def stop(self) -> None:
        """Raise the interrupt the signal deferred (call once the loop has saved)."""
        raise KeyboardInterrupt(f"stopped by {signal.Signals(self.signals[0]).name}")


@contextlib.contextmanager
def stop_requests() -> Iterator[StopRequest]:
    """Defer SIGINT and SIGTERM to the loop's next check of the yielded request."""
    request = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return

    def defer(signum: int, frame: object) -> None:
        if signum in request.signals:
            raise KeyboardInterrupt
        request.signals.append(signum)

    previous = {}
    for sig in SIGNALS:
        if signal.getsignal(sig) not in (signal.SIG_IGN, None):
            previous[sig] = signal.signal(sig, defer)
    try:
        yield request
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
