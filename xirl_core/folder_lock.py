"""One process at a time in a folder: ``folder_lock``, an exclusive ``flock`` on a file in it.

Two processes training into one run folder (a resume started in a second terminal
while the first still runs, two queue scripts that overlap) would interleave their
checkpoints, metrics and replay buffers and silently corrupt the run; two sweep
drivers would run the same cells. The lock is advisory and non-blocking: a held folder
is refused at once with one line naming the holder's pid (written in the lock file),
never waited for. The OS drops the lock when its holder exits or is killed, so a crash
never leaves a folder locked; a holder that lets go removes the file, so a finished
run's folder holds only its own files.

``flock`` locks belong to an open file description, not to a process: a second
``folder_lock`` on the same folder in the same process is refused like any other (the
lock is not re-entrant), while locks on different folders, or on different lock files
of one folder (a sweep's ``.sweep.lock`` and a run's ``.lock``), nest freely. Where
``fcntl`` does not exist (Windows) there is no lock: one process per folder, please.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from xirl_core.errors import XirlError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = ".lock"
WAIT_POLL_S = 0.5  # wait_unlocked's look at the lock: a saving process takes seconds


@contextlib.contextmanager
def folder_lock(folder: Path, what: str, name: str = LOCK_NAME) -> Iterator[None]:
    """Hold ``folder/name`` exclusively for the block (making ``folder`` if need be).
    ``what``, the command ("train-rl", "sweep"), is what a refusal says is running there:
    every command that claims one kind of folder passes the same."""
    folder = Path(folder)
    if fcntl is None:  # pragma: no cover - Windows
        yield
        return
    path = folder / name
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise XirlError(f"cannot write to {folder}: {exc.strerror or exc}") from exc
    fd = _acquire(path, folder, what)
    try:
        yield
    finally:
        # Removed while still held: whoever opened the old file meanwhile sees that it is
        # no longer the folder's lock file once it gets the lock (``_acquire``) and retries.
        if _is_file_of(fd, path):
            with contextlib.suppress(OSError):
                path.unlink()
        os.close(fd)  # releases the lock


def check_unlocked(folder: Path, what: str, name: str = LOCK_NAME) -> None:
    """Refuse now, as ``folder_lock`` would, if another process holds the folder; takes
    nothing and creates nothing. For a command that reads for a while before it claims
    the folder: a second terminal hears at once, not after the slow part."""
    if fcntl is None:  # pragma: no cover - Windows
        return
    path = Path(folder) / name
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:  # no lock file: nobody holds it (unreadable: folder_lock says why)
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise XirlError(_held(path, Path(folder), what)) from None
    except OSError:
        return  # a file system without flock: folder_lock reports it
    finally:
        os.close(fd)


def wait_unlocked(
    folder: Path,
    what: str,
    seconds: float,
    name: str = LOCK_NAME,
    on_wait: Callable[[str], None] | None = None,
) -> None:
    """``check_unlocked``, after waiting up to ``seconds`` for the holder to let go. For
    a sweep's cell, where the sweep's own lock rules out a second driver: the holder is
    then a worker of a driver killed a moment ago, saving its checkpoint before it
    exits, and the rerun should take the folder after it rather than fail the cell and
    skip all that depends on it. ``on_wait`` hears once that it waits, and for whom."""
    deadline = time.monotonic() + seconds
    told = False
    while True:
        try:
            check_unlocked(folder, what, name)
            return
        except XirlError as exc:
            if time.monotonic() >= deadline:
                raise
            if not told and on_wait is not None:
                on_wait(f"waiting up to {seconds:.0f} s: {exc}")
                told = True
        time.sleep(WAIT_POLL_S)


def has_entries(folder: Path) -> bool:
    """Whether ``folder`` exists and holds anything but a run's lock file (the checks
    that refuse a folder of foreign files must not count the lock)."""
    folder = Path(folder)
    return folder.is_dir() and any(p.name != LOCK_NAME for p in folder.iterdir())


def _acquire(path: Path, folder: Path, what: str) -> int:
    """An open descriptor of ``path`` holding its lock, with this process's pid in it."""
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise XirlError(f"cannot write to {folder}: {exc.strerror or exc}") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise XirlError(_held(path, folder, what)) from None
        except OSError as exc:
            os.close(fd)
            raise XirlError(f"cannot lock {path}: {exc.strerror or exc}") from exc
        if _is_file_of(fd, path):
            break
        os.close(fd)  # its holder removed it as we opened it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
    except OSError as exc:  # a full disk: let go rather than hold a lock nobody uses
        os.close(fd)
        raise XirlError(f"cannot write to {folder}: {exc.strerror or exc}") from exc
    return fd


def _is_file_of(fd: int, path: Path) -> bool:
    """Whether ``fd`` is the file now at ``path`` (not one removed or replaced since)."""
    try:
        here, there = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def _held(path: Path, folder: Path, what: str) -> str:
    """The refusal, with the holder's pid when its file already says it."""
    try:
        pid = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        pid = ""
    holder = f" (pid {pid})" if pid.isdigit() else ""
    return f"another xirl {what} is running in {folder}{holder}; wait for it or use another folder"
