"""Entry point of the ``xirl`` executable: one typer app, one module per subcommand."""

from __future__ import annotations

import sys

import typer

from xirl_cli.commands import (
    collect,
    embed_goal,
    eval_alignment,
    pretrain,
    report,
    sweep,
    train_rl,
    visualize,
)
from xirl_cli.options import XirlCommand, XirlGroup
from xirl_core import __version__

app = typer.Typer(
    cls=XirlGroup,
    name="xirl",
    help="Learn rewards from videos of other embodiments (XIRL), on X-MAGICAL.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"xirl {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Learn rewards from videos of other embodiments (XIRL), on X-MAGICAL."""


app.command("collect", cls=XirlCommand)(collect.collect)
app.command("pretrain", cls=XirlCommand)(pretrain.pretrain)
app.command("embed-goal", cls=XirlCommand)(embed_goal.embed_goal)
app.command("eval-alignment", cls=XirlCommand)(eval_alignment.eval_alignment)
app.command("train-rl", cls=XirlCommand)(train_rl.train_rl)
app.command("sweep", cls=XirlCommand)(sweep.sweep)
app.command("report", cls=XirlCommand)(report.report)
app.add_typer(visualize.app, name="visualize")


def run() -> None:
    """Console-script entry: command-line mistakes become one ``error:`` line, exit 2.

    typer's default draws a usage box; a flag typed wrong should read like every other
    bad input here (one line naming the problem).
    """
    try:
        code = app(standalone_mode=False)
    except typer.TyperException as exc:  # usage errors: bad value, unknown option...
        ctx = getattr(exc, "ctx", None)
        if type(exc).__name__ == "NoArgsIsHelpError":  # typer has printed the help
            code = 0
        else:
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            typer.echo(f"error: {' '.join(exc.format_message().split())}{hint}", err=True)
            code = exc.exit_code
    except typer.Abort:
        typer.echo("interrupted", err=True)
        code = 130
    sys.exit(code if isinstance(code, int) else 0)
