"""``xirl report SWEEP -o DIR``: a sweep's learning curves and results table."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from xirl_cli.errors import user_errors


def report(
    sweep_dir: Annotated[
        Path, typer.Argument(metavar="SWEEP", help="A sweep folder (xirl sweep --out).")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder to write the report into.")],
) -> None:
    """Learning curves (PNG, PDF) and results tables (Markdown, CSV) of a sweep.

    One panel per embodiment, one line per algorithm (mean and std over seeds); the
    table gives the final success, the steps to 50% and 80% success and the encoder's
    Kendall's tau; per_seed.md and per_seed.csv give every run's own success.
    """
    with user_errors():
        from xirl_core.sweep.report import write_report

        written = write_report(sweep_dir, out)
    markdown = next(p for p in written if p.suffix == ".md")
    table = markdown.read_text(encoding="utf-8").splitlines()
    typer.echo("\n".join(line for line in table if line.startswith("|")))
    for path in written:
        typer.echo(f"wrote {path}")
