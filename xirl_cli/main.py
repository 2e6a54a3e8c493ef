"""Entry point of the ``xirl`` executable: one typer app, one module per subcommand."""

from __future__ import annotations

import typer

from xirl_cli.commands import collect, visualize
from xirl_core import __version__

app = typer.Typer(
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


app.command("collect")(collect.collect)
app.add_typer(visualize.app, name="visualize")
