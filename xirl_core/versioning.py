"""Which code made a result: the package version, plus the git commit when run from a
checkout (a run folder should say exactly what produced it)."""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

from xirl_core import __version__

SOURCE = Path(__file__).resolve().parent.parent


def _git(*args: str) -> str:
    done = subprocess.run(
        ["git", "-C", str(SOURCE), *args], capture_output=True, text=True, timeout=5, check=True
    )
    return done.stdout.strip()


@functools.cache
def code_version() -> str:
    """``0.1.0`` or ``0.1.0+g1a2b3c4`` (``-dirty`` with uncommitted changes)."""
    try:
        commit = _git("rev-parse", "--short", "HEAD")
        dirty = _git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+g{commit}{'-dirty' if dirty else ''}" if commit else __version__
