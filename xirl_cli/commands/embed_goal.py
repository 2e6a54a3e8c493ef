"""``xirl embed-goal RUN``: what a pretraining run's reward needs (goal, scale, kind)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from xirl_cli.errors import user_errors
from xirl_cli.options import DeviceOption
from xirl_core.config.fields import DISTANCE_NAMES


def embed_goal(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN", help="A pretraining run folder.")],
    data: Annotated[
        Path | None,
        typer.Option("--data", help="Dataset folder (default: the one the run trained on)."),
    ] = None,
    distance: Annotated[
        str | None,
        typer.Option(
            help=f"{DISTANCE_NAMES.spoken()}; distance-to-goal rewards only (default: l2)."
        ),
    ] = None,
    device: DeviceOption = "auto",
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Write the reward even when the encoder does not separate first from "
            "last frames (a run that learned nothing).",
        ),
    ] = False,
) -> None:
    """Make a run's reward: writes reward.json (and goal.npy for a distance reward).

    A distance-to-goal reward (every algorithm but the goal classifier): the goal is the
    mean embedding of the training videos' last frames, the scale 1 / the mean distance
    of their first frames to it; refused when that distance is ~0 against the goal's
    norm (an encoder that learned nothing) unless --force. A goal classifier's reward
    is its goal probability.
    """
    with user_errors():
        from xirl_core.devices import resolve_device
        from xirl_core.io import check_writable
        from xirl_core.reward import describe_reward
        from xirl_core.reward import embed_goal as embed

        if run_dir.is_dir():  # refused before the frames are embedded
            check_writable(run_dir / "reward.json", "the reward")
        info = embed(run_dir, data, distance=distance, device=resolve_device(device), force=force)
    typer.echo(
        f"goal of {run_dir}: {info['num_videos']} training videos of "
        f"{', '.join(info['embodiments'])}; {describe_reward(info)}; render frames at "
        f"{info['render_size']} px"
    )
    written = [run_dir / info["goal_file"]] if "goal_file" in info else []
    typer.echo(f"wrote {' and '.join(str(p) for p in [*written, run_dir / 'reward.json'])}")
