"""How a command stopped by Ctrl-C or a SIGTERM (``kill``, a cluster scheduler's
pre-emption) ends: the same way for both, with exit status 130 and, for a training
run (whose folder keeps its last checkpoint), the command that continues it."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

import typer

from xirl_cli.progress import RunProgress

EXIT_INTERRUPTED = 130  # the shell's convention for a run ended by SIGINT (128 + 2)


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt for the block, as Ctrl-C does, so that a job
    killed by a scheduler or ``kill`` winds down the way an interrupted one does (its
    workers stopped, its files closed, the line that says how to continue) instead of
    vanishing mid-write."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def interruptible(command: str, run_dir: Path, bar: RunProgress) -> Iterator[None]:
    """Ctrl-C or SIGTERM: stop the progress display, say how to continue, exit 130; the
    display stops in any case."""
    try:
        with terminate_as_interrupt():
            yield
    except KeyboardInterrupt:
        bar.stop()
        typer.echo(
            f"interrupted: the last checkpoint is kept; continue with "
            f"`xirl {command} --resume --out {run_dir}`",
            err=True,
        )
        raise typer.Exit(EXIT_INTERRUPTED) from None
    finally:
        bar.stop()
