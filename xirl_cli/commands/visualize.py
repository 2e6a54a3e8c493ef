"""``xirl visualize ...``: figures of datasets and of pretraining runs.

The run figures (reward, alignment, embeddings) load torch, so their core is imported
inside the command: ``xirl --help`` and ``visualize dataset`` stay quick.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from xirl_cli.errors import fail, user_errors
from xirl_cli.options import DeviceOption, XirlCommand, XirlGroup, field_option, given
from xirl_core.config import VisualizeDatasetConfig
from xirl_core.viz.dataset_plots import plot_dataset_heatmaps

V = VisualizeDatasetConfig

app = typer.Typer(
    cls=XirlGroup,
    help="Draw figures of datasets, pretraining runs and RL runs.",
    no_args_is_help=True,
)


@app.command("dataset", cls=XirlCommand)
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


FPS_HELP = (
    "Frame rate of the video written (default: the source video's own; 8, the env's "
    "control rate, for a folder of frames)."
)


@app.command("reward", cls=XirlCommand)
def reward(
    videos: Annotated[
        list[Path],
        typer.Argument(
            metavar="VIDEO",
            help="Video files (.mp4, .avi, .webm) or folders of numbered frames (0.png, ...).",
        ),
    ],
    run: Annotated[
        Path,
        typer.Option("--run", help="Pretraining run whose goal is embedded (xirl embed-goal)."),
    ],
    out: Annotated[
        Path, typer.Option("-o", "--out", help="Image file to write (.png, .pdf, .svg...).")
    ],
    overlay: Annotated[
        Path | None,
        typer.Option(
            "--overlay", help="Also write the video (one VIDEO only) with its reward curve (.mp4)."
        ),
    ] = None,
    device: DeviceOption = "auto",
    fps: Annotated[float | None, typer.Option(help=FPS_HELP)] = None,
) -> None:
    """The learned reward of videos over time, one line each (XIRL paper, Fig. 6).

    The env reward is drawn below when a video's folder holds rewards.npy (for a file
    NAME.mp4: the folder NAME/ beside it). --overlay also writes the one video with its
    reward curve growing under each frame.
    """
    with user_errors():
        from xirl_core.viz.reward_plots import plot_rewards

        paths = plot_rewards(run, videos, out, overlay=overlay, device=device, fps=fps)
    for path in paths:
        typer.echo(f"wrote {path}")


@app.command("alignment", cls=XirlCommand)
def alignment(
    run: Annotated[Path, typer.Argument(metavar="RUN", help="Pretraining run folder.")],
    query: Annotated[
        Path, typer.Option("--query", help="Video (file or frame folder) whose frames are matched.")
    ],
    reference: Annotated[
        Path, typer.Option("--reference", help="Video (file or frame folder) to match them in.")
    ],
    out: Annotated[Path, typer.Option("-o", "--out", help="Video file to write (.mp4).")],
    device: DeviceOption = "auto",
    fps: Annotated[float | None, typer.Option(help=FPS_HELP)] = None,
) -> None:
    """A video of each query frame beside its nearest reference frame in embedding space.

    Works on any run folder (no embedded goal needed); one output frame per query frame,
    at the query's frame rate unless --fps says otherwise.
    """
    with user_errors():
        from xirl_core.viz.alignment_video import write_alignment_video

        path = write_alignment_video(run, query, reference, out, device=device, fps=fps)
    typer.echo(f"wrote {path}")


@app.command("embeddings", cls=XirlCommand)
def embeddings(
    run: Annotated[Path, typer.Argument(metavar="RUN", help="Pretraining run folder.")],
    data: Annotated[Path, typer.Option("--data", help="Dataset folder (holds train/, valid/).")],
    out: Annotated[
        Path, typer.Option("-o", "--out", help="Image file to write (.png, .pdf, .svg...).")
    ],
    split: Annotated[str, typer.Option(help="Split whose videos are embedded.")] = "valid",
    videos_per_embodiment: Annotated[
        int, typer.Option(help="The first this many videos of each embodiment.")
    ] = 3,
    method: Annotated[str, typer.Option(help="Projection to 2-D: pca or tsne.")] = "pca",
    embodiments: Annotated[
        str | None,
        typer.Option(help="Only these embodiments, comma-separated (default: all in the split)."),
    ] = None,
    device: DeviceOption = "auto",
) -> None:
    """Embeddings of a few videos per embodiment in 2-D (PCA or t-SNE).

    Every frame of the first videos of each embodiment, coloured by embodiment and
    shaded by its time in the video (light = start, dark = end); the body held out of
    the run's training is drawn as triangles.
    """
    with user_errors():
        from xirl_core.viz.embedding_plots import plot_embeddings

        path = plot_embeddings(
            run,
            data,
            out,
            split=split,
            videos_per_embodiment=videos_per_embodiment,
            method=method,
            embodiments=embodiments,
            device=device,
        )
    typer.echo(f"wrote {path}")


@app.command("scenes", cls=XirlCommand)
def scenes(
    run: Annotated[
        Path, typer.Argument(metavar="RUN", help="Pretraining run with an embedded goal.")
    ],
    out: Annotated[
        Path, typer.Option("-o", "--out", help="Image file to write (.png, .pdf, .svg...).")
    ],
    embodiments: Annotated[
        str | None,
        typer.Option(help="Only these embodiments, comma-separated (default: all four)."),
    ] = None,
    device: DeviceOption = "auto",
) -> None:
    """Hand-placed X-MAGICAL scenes with the reward each gets, a row per body.

    The picture of `xirl eval-alignment --scenes`: two of three blocks in with the robot
    below them, parked in the goal zone, fetching the third..., and all three in; the
    worst finished and the best unfinished scene are framed, the finish margin (their
    difference) beside each row.
    """
    with user_errors():
        from xirl_core.config.fields import parse_embodiments
        from xirl_core.viz.scene_plots import plot_scenes

        chosen = None
        if embodiments:
            try:
                chosen = parse_embodiments(embodiments)
            except ValueError as exc:
                fail(f"invalid --embodiments {embodiments!r}: {exc}")
        path = plot_scenes(run, out, chosen, device=device)
    typer.echo(f"wrote {path}")


@app.command("curves", cls=XirlCommand)
def curves(
    runs: Annotated[
        list[Path], typer.Argument(metavar="RUN", help="RL run folders (xirl train-rl).")
    ],
    out: Annotated[Path, typer.Option("-o", "--out", help="Image file to write (.png, .pdf...).")],
    title: Annotated[str | None, typer.Option(help="Title of the plot.")] = None,
) -> None:
    """Learning curves: eval success against env steps; runs differing only in their
    -sN seed suffix are drawn as one line (mean) with a band (standard deviation)."""
    with user_errors():
        from xirl_core.viz.learning_curves import plot_learning_curves

        path = plot_learning_curves(runs, out, title)
    typer.echo(f"wrote {path}")
