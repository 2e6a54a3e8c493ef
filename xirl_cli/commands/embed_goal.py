"""``xirl embed-goal RUN``: the goal embedding and reward scale of a pretraining run."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from xirl_cli.errors import user_errors


def embed_goal(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN", help="A pretraining run folder.")],
    data: Annotated[
        Path | None,
        typer.Option("--data", help="Dataset folder (default: the one the run trained on)."),
    ] = None,
    distance: Annotated[
        str, typer.Option(help="l2 (the reference's, default) or squared (the paper's text).")
    ] = "l2",
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "cpu",
) -> None:
    """Embed a run's goal and reward scale: writes goal.npy and reward.json.

    The goal is the mean embedding of the training videos' last frames; the scale is 1 /
    the mean distance of their first frames to it.
    """
    with user_errors():
        from xirl_core.devices import resolve_device
        from xirl_core.reward import embed_goal as embed

        info = embed(run_dir, data, distance=distance, device=resolve_device(device))
    typer.echo(
        f"goal of {run_dir}: {info['num_videos']} training videos of "
        f"{', '.join(info['embodiments'])}; distance {info['distance']}, distance_scale "
        f"{info['distance_scale']:.4g} (mean first-frame distance "
        f"{info['mean_first_frame_distance']:.4g}); render frames at {info['render_size']} px"
    )
    typer.echo(f"wrote {run_dir / 'goal.npy'} and {run_dir / 'reward.json'}")
