"""``xirl visualize ...``: figures of datasets (and, later, of runs)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from xirl_cli.errors import user_errors
from xirl_cli.options import field_option, given
from xirl_core.config import VisualizeDatasetConfig
from xirl_core.viz.dataset_plots import plot_dataset_heatmaps

V = VisualizeDatasetConfig

app = typer.Typer(help="Draw figures of datasets.", no_args_is_help=True)


@app.command("dataset")
def dataset(
    dataset_dir: Annotated[Path, typer.Argument(metavar="DIR", help=V.field_help("dataset"))],
    out: Annotated[Path, typer.Option("-o", "--out", help=V.field_help("out"))],
    split: Annotated[str | None, field_option(V, "split")] = None,
    bins: Annotated[int | None, field_option(V, "bins")] = None,
    sample: Annotated[int | None, field_option(V, "sample")] = None,
) -> None:
    """Heat maps of where each embodiment's agent and the debris went (XIRL paper, Fig. 2)."""
    with user_errors():
        config = VisualizeDatasetConfig(
            dataset=dataset_dir, out=out, **given(split=split, bins=bins, sample=sample)
        )
        path = plot_dataset_heatmaps(
            config.dataset, config.out, split=config.split, bins=config.bins, sample=config.sample
        )
    typer.echo(f"wrote {path}")
