"""``xirl eval-alignment RUN``: does the embedding follow task progress, across bodies?"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from xirl_cli.errors import fail, user_errors
from xirl_cli.options import DeviceOption
from xirl_cli.progress import RunProgress
from xirl_core.config.fields import parse_categories


def eval_alignment(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN", help="A pretraining run folder.")],
    data: Annotated[
        Path | None,
        typer.Option("--data", help="Dataset folder (default: the one the run trained on)."),
    ] = None,
    split: Annotated[str, typer.Option(help="train or valid.")] = "valid",
    embodiments: Annotated[
        str | None, typer.Option(help="Embodiments to score, comma-separated (default: all).")
    ] = None,
    max_videos: Annotated[int, typer.Option(help="Videos per embodiment (reference: 20).")] = 20,
    rollouts: Annotated[
        int, typer.Option(help="Noisy-expert rollouts per embodiment for the reward figure.")
    ] = 20,
    json_path: Annotated[
        Path | None, typer.Option("--json", help="Also write the figures as JSON here.")
    ] = None,
    device: DeviceOption = "auto",
    scenes: Annotated[
        bool,
        typer.Option(
            "--scenes",
            help="Also score hand-placed scenes (0-2 of 3 blocks in, all 3 in) and print "
            "each body's finish margin: worst finished minus best unfinished reward "
            "(positive: the reward's optimum is the task). Needs `xirl embed-goal`.",
        ),
    ] = False,
    checkpoint: Annotated[
        int | None,
        typer.Option(
            metavar="ITER",
            help="Score the run's kept checkpoint of iteration ITER (checkpoints/"
            "iter_<ITER>.pt) instead of its model, with its goal embedded in memory: "
            "nothing is written to the run, which may still be training.",
        ),
    ] = None,
) -> None:
    """Does the embedding follow task progress? Kendall's tau and more, per embodiment.

    Kendall's tau and cycle consistency within a body and across bodies, and the
    reward's Spearman correlation with task progress on demos and noisy rollouts.
    """
    console = Console(stderr=True)
    with user_errors():
        if split not in ("train", "valid"):
            fail(f"--split must be train or valid, got {split!r}")
        if max_videos < 2:
            fail(f"--max-videos must be at least 2, got {max_videos}")
        if rollouts < 0:
            fail(f"--rollouts must be at least 0 (0: no rollouts), got {rollouts}")
        chosen = None
        if embodiments:
            try:  # any category folder of the dataset; evaluate_encoder says which it has
                chosen = parse_categories(embodiments)
            except ValueError as exc:
                fail(f"invalid --embodiments {embodiments!r}: {exc}")
        if json_path is not None:  # refused now, not after all the work
            from xirl_core.io import check_writable

            check_writable(json_path, "the report")
        from xirl_core.devices import resolve_device
        from xirl_core.evaluation.encoder_report import evaluate_encoder, write_report

        progress = RunProgress(console, ("stage",))
        progress.add("eval-alignment", None)
        try:
            report = evaluate_encoder(
                run_dir,
                data,
                split=split,
                embodiments=chosen,
                max_videos=max_videos,
                rollouts=rollouts,
                device=resolve_device(device),
                on_progress=lambda text: progress.update("eval-alignment", stage=text),
                scenes=scenes,
                checkpoint=checkpoint,
            )
        finally:
            progress.stop()
        if json_path is not None:
            write_report(report, json_path)
    # A table of ten columns needs more than the 80 a pipe is given by default.
    out = Console(width=None if sys.stdout.isatty() else 120)
    out.print(report_table(report))
    if report.get("scenes"):
        out.print(scenes_table(report))
    if not report["has_reward"]:
        typer.echo(f"(no reward figures: run `xirl embed-goal {run_dir}` first)")
    if json_path is not None:
        typer.echo(f"wrote {json_path}")


def report_table(report: dict[str, Any]) -> Table:
    which = f" ({report['checkpoint']})" if report.get("checkpoint") else ""
    table = Table(
        title=f"{report['run']}{which}: {report['split']} split, "
        f"up to {report['max_videos']} videos"
    )
    for name in ("embodiment", "videos"):
        table.add_column(name)
    for name in ("tau", "cyc 2", "cyc 3", "tau x", "cyc 2 x", "cyc 3 x", "rho demos", "rho roll"):
        table.add_column(name, justify="right")
    for emb, entry in report["embodiments"].items():
        mark = " (held out)" if entry["held_out"] else ""
        within, cross, reward = entry["within"] or {}, entry["cross"] or {}, entry["reward"] or {}
        cells = [
            within.get("kendall_tau"),
            within.get("cycle_2way"),
            within.get("cycle_3way"),
            cross.get("kendall_tau"),
            cross.get("cycle_2way"),
            cross.get("cycle_3way"),
            reward.get("demos_spearman"),
            reward.get("rollouts_spearman"),
        ]
        table.add_row(
            f"{emb}{mark}", str(entry["videos"]), *("-" if c is None else f"{c:.3f}" for c in cells)
        )
    return table


def scenes_table(report: dict[str, Any]) -> Table:
    table = Table(
        title="finish margin: worst finished scene minus best unfinished scene "
        "(optimum: best finished minus best unfinished)"
    )
    table.add_column("embodiment")
    table.add_column("margin", justify="right")
    table.add_column("optimum", justify="right")
    table.add_column("worst finished (3 of 3 in)")
    table.add_column("best unfinished")
    for emb, entry in report["scenes"].items():
        worst, best = entry["worst_finished"], entry["best_unfinished"]
        optimum = entry.get("optimum_margin")  # absent from reports of earlier versions
        table.add_row(
            emb,
            f"{entry['finish_margin']:+.3f}",
            "-" if optimum is None else f"{optimum:+.3f}",
            f"{worst['reward']:+.3f} {worst['name']}",
            f"{best['reward']:+.3f} {best['name']}",
        )
    return table
