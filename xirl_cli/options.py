"""Typer options whose help text comes from a config field, so the two never drift apart.

Options are declared ``Annotated[T | None, field_option(...)] = None`` and only the
flags a user gave reach the config, so the defaults live in one place: the model.
"""

from __future__ import annotations

from typing import Any

import typer
from pydantic import BaseModel
from pydantic_core import PydanticUndefined


def field_option(model: type[BaseModel], name: str, *flags: str, **kwargs: Any) -> Any:
    """A ``typer.Option`` (for ``Annotated[T | None, ...] = None``) of ``model``'s field
    ``name``, its help text the field's description and default."""
    info = model.model_fields[name]
    default = info.default
    if info.default_factory is not None:
        default = info.default_factory()  # type: ignore[call-arg]
    help_text = info.description or ""
    if default is not PydanticUndefined and default is not None:
        shown = ",".join(map(str, default)) if isinstance(default, list) else default
        help_text += f" (default: {shown})"
    names = flags or (f"--{name.replace('_', '-')}",)
    return typer.Option(*names, help=help_text, **kwargs)


def given(**values: Any) -> dict[str, Any]:
    """The options the user actually passed (those not left at None)."""
    return {k: v for k, v in values.items() if v is not None}
