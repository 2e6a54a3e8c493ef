"""What every training command shares: the rules of ``--resume``, and
how an interrupted run is reported (the run folder keeps its last checkpoint), whether
Ctrl-C or a SIGTERM (``kill``, a cluster scheduler's pre-emption) stopped it."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer

from xirl_cli.errors import fail
from xirl_cli.progress import RunProgress
from xirl_core.folder_kinds import refuse_other_kind
from xirl_core.run_folder import CONFIG_FILE

EXIT_INTERRUPTED = 130  # the shell's convention for a run ended by SIGINT (128 + 2)

# The options every layered-settings command takes, declared once.
ConfigFileOption = Annotated[
    Path | None, typer.Option("--config", help="A YAML file of settings, on top of the preset.")
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="A setting by its dotted key (a.b=1, the value parsed as YAML); repeatable.",
    ),
]
ResumeOption = Annotated[
    bool, typer.Option("--resume", help="Continue the run in --out from its last checkpoint.")
]


def resume_base(out: Path | None, preset: str | None, kind: str) -> Path:
    """The run folder ``--resume`` continues, one of ``kind`` (``xirl_core.folder_kinds``);
    refuses what cannot be resumed."""
    if out is None:
        fail("--resume needs --out, the run folder to continue")
    refuse_other_kind(out, kind)
    if not (out / CONFIG_FILE).is_file():
        fail(f"nothing to resume: {out} holds no run (no {CONFIG_FILE})")
    if preset is not None:
        fail("--preset cannot change a run being resumed; drop it, or use another --out")
    return out


def refuse_existing(run_dir: Path, resume: bool) -> None:
    """A folder holding a run is only continued on purpose."""
    if not resume and (run_dir / CONFIG_FILE).is_file():
        fail(f"{run_dir} already holds a run; add --resume to continue it, or another --out")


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
