"""Options and commands whose ``--help`` reads in one style.

Options of a config field are declared ``Annotated[T | None, field_option(...)] = None``
and only the flags a user gave reach the config, so the defaults live in one place:
the model. Every command and group is built with ``XirlCommand`` / ``XirlGroup``, which
restyle what typer would otherwise show in three ways: a default is stated once, as
``(default: X)`` at the end of the help (typer would add its own ``[default: X]``, and
a field's help already says it), an on/off flag shows no ``<bool>`` value it does
not take, and a docstring's paragraphs reflow to the terminal (typer keeps the source's
line breaks after the first paragraph, so an 80-column help ended lines after one word).
"""

from __future__ import annotations

import inspect
import re
from enum import Enum
from pathlib import Path, PurePath
from typing import Annotated, Any

import typer
from pydantic import BaseModel
from pydantic_core import PydanticUndefined
from typer.core import TyperCommand, TyperGroup

DEFAULT_MARK = "(default: "


def field_option(model: type[BaseModel], name: str, *flags: str, **kwargs: Any) -> Any:
    """A ``typer.Option`` (for ``Annotated[T | None, ...] = None``) of ``model``'s field
    ``name``, its help text the field's description and default."""
    info = model.model_fields[name]
    default = info.default
    if info.default_factory is not None:
        default = info.default_factory()  # type: ignore[call-arg]
    help_text = info.description or ""
    if default is not PydanticUndefined and default is not None:
        help_text = with_default(help_text, plain_default(default, ","))
    names = flags or (f"--{name.replace('_', '-')}",)
    return typer.Option(*names, help=help_text, **kwargs)


def given(**values: Any) -> dict[str, Any]:
    """The options the user actually passed (those not left at None)."""
    return {k: v for k, v in values.items() if v is not None}


def plain_default(value: Any, separator: str = ", ") -> str:
    """A default as a user types it: a path's POSIX form, a list joined by
    ``separator``; "" for None or click's no-default sentinel (nothing to show)."""
    if isinstance(value, Enum):
        value = value.value
    if isinstance(value, PurePath):
        return value.as_posix()
    if isinstance(value, list | tuple):
        return separator.join(plain_default(v, separator) for v in value)
    if isinstance(value, str | int | float):
        return str(value)
    return ""


def restyle(param: Any) -> None:
    """One way to show an option (a typer or click parameter): its default at the end of
    its help, once; a flag without a value type."""
    if param.param_type_name != "option":
        return
    param.show_default = False
    if getattr(param, "is_flag", False):
        param.metavar = ""  # typer's <bool>: a flag takes no value
        return
    shown = "" if callable(param.default) else plain_default(param.default)
    if shown and DEFAULT_MARK not in (param.help or ""):
        param.help = with_default(param.help or "", shown)


def with_default(help_text: str, shown: str) -> str:
    """``help_text`` with ``(default: shown)`` at its end, before its full stop:
    "Videos per embodiment (default: 20)."."""
    text = help_text.rstrip()
    stop = "." if text.endswith(".") else ""
    return f"{text.removesuffix('.')} {DEFAULT_MARK}{shown}){stop}".lstrip()


def help_paragraphs(help_text: str) -> list[str]:
    """The paragraphs of a help text as written, up to click's ``\\f`` (what follows it
    is not for the help)."""
    return re.split(r"\n\s*\n", help_text.partition("\f")[0].strip())


def reflowed(help_text: str) -> str:
    """``help_text`` with each paragraph's single line breaks made spaces, so the
    terminal wraps it; a paragraph marked ``\\b`` (click's "keep my lines") and what
    follows a ``\\f`` are left as written."""
    shown, cut, hidden = help_text.partition("\f")
    paragraphs = [p if p.startswith("\b") else p.replace("\n", " ") for p in help_paragraphs(shown)]
    ending = shown[len(shown.rstrip()) :] if cut else ""
    return "\n\n".join(paragraphs) + ending + cut + hidden


class _Restyled:
    """``restyle`` every option of a typer command or group, ``--help`` included (click
    makes that one on demand), and reflow its help."""

    params: list[Any]
    help: str | None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.help:
            self.help = reflowed(inspect.cleandoc(self.help))
        for param in self.params:
            restyle(param)

    def get_help_option(self, ctx: Any) -> Any:
        option = super().get_help_option(ctx)  # type: ignore[misc]
        if option is not None:
            restyle(option)
        return option


class XirlCommand(_Restyled, TyperCommand):
    """A typer command in the one style of ``xirl --help``."""


class XirlGroup(_Restyled, TyperGroup):
    """A typer group (``xirl``, ``xirl visualize``) in the same style."""


# One --device, described and defaulted alike, for every command that runs a network.
DEVICE_HELP = with_default(
    "Torch device: auto (cuda when torch sees a GPU, else cpu), cpu or cuda.", "auto"
)
DeviceOption = Annotated[str, typer.Option("--device", help=DEVICE_HELP)]
# pretrain and train-rl: None leaves the device to the config's layers (auto by default).
LayeredDeviceOption = Annotated[str | None, typer.Option("--device", help=DEVICE_HELP)]

# The options every layered-settings command (pretrain, train-rl) takes, declared once.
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
