"""Turn the errors a user can fix into one line on stderr and a non-zero exit.

Commands run their body inside ``user_errors()``; anything else (a bug) still shows
its traceback, because hiding it would make it harder to fix.
"""

from __future__ import annotations

import contextlib
import errno
from collections.abc import Iterator
from typing import Any, NoReturn

import typer
from pydantic import ValidationError

from xirl_core.errors import XirlError
from xmagical import XMagicalError

EXIT_USER_ERROR = 1


def fail(message: str) -> NoReturn:
    """Print ``error: message`` (one line) to stderr and exit with status 1."""
    typer.echo(f"error: {' '.join(message.split())}", err=True)
    raise typer.Exit(EXIT_USER_ERROR)


def flag_name(loc: tuple[Any, ...]) -> str:
    """The CLI flag of a config field: ("num_demos",) -> --num-demos."""
    if not loc:
        return "input"
    head = f"--{str(loc[0]).replace('_', '-')}"
    return head + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc[1:])


def setting_name(loc: tuple[Any, ...]) -> str:
    """The dotted key of a nested setting, as ``--set`` takes it: loss.temperature."""
    return ".".join(str(p) for p in loc) or "settings"


def describe_validation_error(exc: ValidationError, as_settings: bool = False) -> str:
    """One line naming each bad flag (or, ``as_settings``, dotted setting key), the value
    given and what is allowed."""
    parts = []
    for err in exc.errors(include_url=False):
        msg = str(err["msg"]).removeprefix("Value error, ")
        loc = tuple(err.get("loc", ()))
        name = setting_name(loc) if as_settings else flag_name(loc)
        if not loc:  # a check across fields: its message names them; the input is everything
            parts.append(msg)
        elif err["type"] == "missing":
            parts.append(f"{name} is required")
        else:
            parts.append(f"invalid {name} {err.get('input')!r}: {msg}")
    return "; ".join(parts)


@contextlib.contextmanager
def user_errors(as_settings: bool = False) -> Iterator[None]:
    """Report pydantic validation errors and xirl/xmagical input errors as one line.

    ``as_settings``: name bad values by their dotted key (commands whose config is
    layered from presets, files and ``--set``, where a key may have no flag of its own).
    """
    try:
        yield
    except ValidationError as exc:
        fail(describe_validation_error(exc, as_settings))
    except (XirlError, XMagicalError) as exc:
        fail(str(exc))
    except OSError as exc:
        if exc.errno not in WRITE_ERRNOS:
            raise
        fail(write_failure(exc))
    except RuntimeError as exc:  # torch.save reports a failed write so
        if "failed writing file" not in str(exc):
            raise
        fail(f"cannot write a checkpoint: {str(exc).split(':')[-1].strip()} (is the disk full?)")


# What the disk or the file system refuses: no space, no permission, read-only, a file
# where a folder should be. Finished work is kept (every write is atomic), so the user
# frees the space or fixes the folder and reruns.
WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOTDIR,
     errno.EISDIR}
)  # fmt: skip


def write_failure(exc: OSError) -> str:
    where = f" {exc.filename}" if exc.filename else ""
    reason = exc.strerror or type(exc).__name__
    hint = "; free some space and run again" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else ""
    return f"cannot write{where}: {reason}{hint} (what was finished is kept)"
