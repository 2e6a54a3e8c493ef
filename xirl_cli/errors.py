"""Turn the errors a user can fix into one line on stderr and a non-zero exit.

Commands run their body inside ``user_errors()``; anything else (a bug) still shows
its traceback, because hiding it would make it harder to fix.
"""

from __future__ import annotations

import contextlib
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
