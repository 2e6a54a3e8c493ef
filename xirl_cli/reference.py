"""Generate the Markdown CLI reference (docs/cli.md) from the typer app itself.

The reference is read off the command tree that typer builds (``typer.main.get_command``):
every command and subcommand, its usage line, its help text and a table of its
arguments and options. Nothing is listed by hand, so a new command or flag appears the
next time the page is generated, and ``tests/test_cli_reference.py`` fails while
docs/cli.md is older than the code.

The text depends on the code only: no terminal width, no environment variable, and
defaults printed as plain text (a ``Path`` as its POSIX form).

    python -m xirl_cli.reference                      # print to stdout
    python -m xirl_cli.reference --write docs/cli.md  # (re)write the page, atomically
    python -m xirl_cli.reference --check docs/cli.md  # exit 1 when the page is stale
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterator, Sequence
from enum import Enum
from pathlib import Path
from typing import Any

import typer
import typer.main

from xirl_cli.options import DEFAULT_MARK, help_paragraphs, plain_default
from xirl_core.io import atomic_write_bytes

DEFAULT_PAGE = "docs/cli.md"
REGENERATE = f"python -m xirl_cli.reference --write {DEFAULT_PAGE}"

# click's plain types, for a click-built command tree (typer before it vendored click):
# named as typer names them, so both trees read alike.
_CLICK_TYPE_NAMES = {
    "text": "str",
    "integer": "int",
    "float": "float",
    "boolean": "bool",
    "path": "path",
    "file": "file",
    "uuid": "uuid",
}


def walk(command: Any, ctx: Any) -> Iterator[tuple[Any, Any]]:
    """``(command, context)`` for ``command`` and every visible subcommand, depth first,
    in the order the group lists them (the order ``--help`` shows)."""
    yield command, ctx
    list_commands = getattr(command, "list_commands", None)
    if list_commands is None:
        return
    for name in list_commands(ctx):
        sub = command.get_command(ctx, name)
        if sub is None or sub.hidden:
            continue
        yield from walk(sub, type(ctx)(sub, info_name=name, parent=ctx))


def root_context(command: Any, prog_name: str) -> Any:
    """A context of the root command that parses nothing (help and usage only)."""
    return command.context_class(command, info_name=prog_name)


def render(app: typer.Typer, prog_name: str = "xirl", regenerate: str = REGENERATE) -> str:
    """The whole reference page of ``app`` as Markdown (ends with one newline)."""
    return render_command(typer.main.get_command(app), prog_name, regenerate)


def render_command(root: Any, prog_name: str, regenerate: str = REGENERATE) -> str:
    """The reference page of a click command tree (what typer builds from an app)."""
    entries = list(walk(root, root_context(root, prog_name)))
    lines = [
        f"# `{prog_name}` command reference",
        "",
        f"Generated from the typer app by `{regenerate}`; do not edit by hand.",
        "Every command also takes `--help`.",
        "",
    ]
    for command, ctx in entries[1:]:
        indent = "  " * (_depth(ctx) - 1)
        summary = _first_paragraph(command)
        tail = f": {_cell(summary)}" if summary else ""
        lines.append(f"{indent}- [`{ctx.command_path}`](#{anchor(ctx.command_path)}){tail}")
    if len(entries) > 1:
        lines.append("")
    for command, ctx in entries:
        lines += _section(command, ctx)
    return "\n".join(lines).rstrip("\n") + "\n"


def anchor(heading: str) -> str:
    """The fragment GitHub gives a heading: lower case, spaces to dashes, most
    punctuation dropped ("xirl embed-goal" -> "xirl-embed-goal")."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


# -- one command -----------------------------------------------------------------------
def _section(command: Any, ctx: Any) -> list[str]:
    level = "#" * min(2 + max(_depth(ctx) - 1, 0), 6)
    usage = " ".join([ctx.command_path, *command.collect_usage_pieces(ctx)])
    lines = [f"{level} {ctx.command_path}", "", "```", usage, "```", ""]
    for paragraph in _paragraphs(command.help):
        lines += [paragraph, ""]
    # command.params leaves out the --help option click adds to every command.
    params = [p for p in command.params if not getattr(p, "hidden", False)]
    arguments = [p for p in params if p.param_type_name == "argument"]
    options = [p for p in params if p.param_type_name == "option"]
    for title, group in (("Arguments", arguments), ("Options", options)):
        if not group:
            continue
        lines += [f"{title}:", "", "| name | type | default | help |", "|---|---|---|---|"]
        for param in group:
            cells = (_names(param), _type(param, ctx), _default(param, ctx), param.help or "")
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        lines.append("")
    sub = getattr(command, "list_commands", None)
    if sub is not None and ctx.parent is not None:
        lines += ["Subcommands:", ""]
        for name in sub(ctx):
            child = command.get_command(ctx, name)
            if child is None or child.hidden:
                continue
            path = f"{ctx.command_path} {name}"
            summary = _first_paragraph(child)
            tail = f": {_cell(summary)}" if summary else ""
            lines.append(f"- [`{path}`](#{anchor(path)}){tail}")
        lines.append("")
    return lines


def _depth(ctx: Any) -> int:
    depth = 0
    while ctx.parent is not None:
        depth, ctx = depth + 1, ctx.parent
    return depth


def _paragraphs(text: str | None) -> list[str]:
    """Help text as paragraphs of one line each: click's ``\\f`` cuts what follows,
    ``\\b`` (keep line breaks) is dropped, wrapped lines are joined."""
    out = []
    for block in help_paragraphs(text or ""):
        words = " ".join(line.strip() for line in block.splitlines() if line.strip() != "\b")
        if words:
            out.append(words)
    return out


def _first_paragraph(command: Any) -> str:
    paragraphs = _paragraphs(command.help)
    return paragraphs[0] if paragraphs else ""


def _names(param: Any) -> str:
    if param.param_type_name == "argument":
        name = (param.metavar or param.name.upper()).strip()
        return f"`{name}`"
    names = ", ".join(f"`{opt}`" for opt in param.opts)
    if param.secondary_opts:
        names += " / " + ", ".join(f"`{opt}`" for opt in param.secondary_opts)
    return names


def _type(param: Any, ctx: Any) -> str:
    """typer's own label (``int``, ``path``, ``list[str]``, ``a|b``) or, for a plain click
    parameter, the same words from its click type; ``flag`` for an on/off option."""
    if getattr(param, "is_flag", False):
        return "flag"
    display = getattr(param, "display_type", None)
    if display is not None:
        label = display(ctx).strip("<>")
    else:
        kind = param.type
        choices = getattr(kind, "choices", None)
        if choices is not None:
            label = "|".join(str(c.value if isinstance(c, Enum) else c) for c in choices)
        else:
            label = _CLICK_TYPE_NAMES.get(kind.name, kind.name)
        if param.multiple or param.nargs == -1:
            label = f"list[{label}]"
    return label


def _default(param: Any, ctx: Any) -> str:
    """The default as text: "required", nothing for None, on/off for flags, a path's
    POSIX form, lists comma-separated; nothing where the help states it (the help of
    xirl's own options does, ``xirl_cli.options``), so a page says it once."""
    if param.required:
        return "required"
    if DEFAULT_MARK in (param.help or ""):
        return ""
    value = param.get_default(ctx, call=False)
    if callable(value):
        return "(computed)"
    if getattr(param, "is_flag", False):
        if param.secondary_opts:
            return param.opts[0] if value else param.secondary_opts[0]
        return "on" if value else "off"
    return plain_default(value)


def _cell(text: str) -> str:
    """One line of a Markdown table cell: pipes escaped, no line breaks."""
    text = " ".join(str(text).split())
    return text.replace("|", "\\|")


# -- the command line ------------------------------------------------------------------
def check(page: Path, text: str) -> str | None:
    """None when ``page`` holds ``text``; else the one-line reason it is stale."""
    if not page.is_file():
        return f"{page} does not exist; generate it with `{REGENERATE}`"
    if page.read_text(encoding="utf-8") != text:
        return f"{page} is stale (the CLI changed); regenerate it with `{REGENERATE}`"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m xirl_cli.reference",
        description="Print the Markdown reference of the xirl command line.",
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--write", type=Path, metavar="PAGE", help="write it to PAGE (atomically)")
    mode.add_argument("--check", type=Path, metavar="PAGE", help="exit 1 when PAGE differs from it")
    args = parser.parse_args(argv)

    from xirl_cli.main import app

    text = render(app)
    if args.write is not None:
        atomic_write_bytes(args.write, text.encode("utf-8"))
        print(f"wrote {args.write}")
    elif args.check is not None:
        problem = check(args.check, text)
        if problem is not None:
            print(f"error: {problem}", file=sys.stderr)
            return 1
        print(f"{args.check} is up to date")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
