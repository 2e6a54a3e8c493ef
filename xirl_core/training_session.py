"""The frame both trainers run in: pretraining (``xirl_core.pretrain.trainer``) and SAC
(``xirl_core.rl.train``) are each a session that claims its run folder under the
folder's lock, restores from its checkpoint, steps under stop requests saving at its
cadence, and leaves the caller's torch state as it found it.

Kept here once so the two cannot drift: a SIGINT or SIGTERM in either stops after the
step it came in with a checkpoint there (``xirl_core.stop_requests``), and neither
leaves torch's thread count or global random generator changed for its caller (a test
or a sweep worker that trains several runs in one process).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Protocol

import torch

from xirl_core.folder_lock import folder_lock
from xirl_core.stop_requests import stop_requests


class SteppedSession(Protocol):
    """What ``run_steps`` drives: one step of training with its logging and evaluation,
    and the checkpoint kept apart so a stop request can ask for one between steps."""

    def done(self) -> bool:
        """Whether training has reached its end (the last step, or early stopping)."""
        ...

    def step(self) -> None: ...

    def save_due(self) -> bool:
        """Whether the step just made is one the checkpoint cadence saves at."""
        ...

    def save(self) -> None: ...


def run_steps(session: SteppedSession) -> None:
    """Step ``session`` until it is done, saving when due. A stop request saves after
    the step it came in and raises ``KeyboardInterrupt``; the last step is not saved
    here: the session's own end (final evaluation, then save) follows it."""
    with stop_requests() as stop:
        while not session.done():
            session.step()
            if session.done():
                return
            if session.save_due() or stop.requested:
                session.save()
            if stop.requested:
                stop.stop()


@contextlib.contextmanager
def caller_torch_state(threads: int | None, rng_devices: Sequence[int] = ()) -> Iterator[None]:
    """Run the block with ``threads`` torch threads (None or 0: as they are) on a copy of
    torch's global generators (and those of the CUDA ``rng_devices``); the caller's
    thread count and generator states come back afterwards, however the block ends."""
    previous = torch.get_num_threads()
    with torch.random.fork_rng(devices=list(rng_devices)):
        try:
            if threads:
                torch.set_num_threads(threads)
            yield
        finally:
            torch.set_num_threads(previous)


@contextlib.contextmanager
def claimed_folder(run_dir: Path, command: str, claim: Callable[[], None]) -> Iterator[None]:
    """Hold ``run_dir``'s lock for the block (``xirl_core.folder_lock``: made if missing,
    one process at a time), after ``claim`` has checked the folder again under it and
    written the run's config: another process may have claimed the folder since the
    checks made before the inputs were read."""
    with folder_lock(run_dir, command):
        claim()
        yield
