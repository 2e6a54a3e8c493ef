"""``xirl collect``: generate an X-MAGICAL demo dataset (see docs/guide/collect.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from xirl_cli.errors import fail, user_errors
from xirl_cli.options import field_option, given
from xirl_cli.progress import RunProgress
from xirl_core.config import CollectConfig
from xirl_core.data import CollectSummary, DemoEvent, collect_dataset
from xirl_core.data.collect import resolve_policy
from xirl_core.errors import XirlError

C = CollectConfig
EXIT_INTERRUPTED = 130  # the shell's convention for a run ended by SIGINT (128 + 2)


class CollectProgress:
    """Progress per embodiment: demos settled and the share of kept attempts."""

    def __init__(self, config: CollectConfig, console: Console) -> None:
        self.progress = RunProgress(console, ("kept",))
        width = max(map(len, config.embodiments))
        self.labels = {emb: f"collect {emb:<{width}}" for emb in config.embodiments}
        for label in self.labels.values():
            self.progress.add(label, config.num_demos, unit="demos")
        self.kept = dict.fromkeys(config.embodiments, 0)
        self.attempts = dict.fromkeys(config.embodiments, 0)

    def __call__(self, event: DemoEvent) -> None:
        emb = event.embodiment
        self.kept[emb] += event.status == "kept"
        self.attempts[emb] += event.attempts
        share = self.kept[emb] / max(self.attempts[emb], 1)
        kept = f"kept {self.kept[emb]}/{self.attempts[emb]} attempts ({share:.0%})"
        self.progress.update(self.labels[emb], advance=1, kept=kept)

    def stop(self) -> None:
        self.progress.stop()


def print_summary(summary: CollectSummary, config: CollectConfig) -> None:
    """Where the dataset is and, per embodiment, demos, attempts and lengths."""
    s = summary.manifest["settings"]
    typer.echo(
        f"dataset: {summary.root} ({s['format']}, {s['image_size']} px, {s['view']}, "
        f"{s['variant']}, policy {s['policy']} noise {s['noise']})"
    )
    typer.echo(
        f"{'embodiment':<12} {'demos':>6} {'train':>6} {'valid':>6} {'attempts':>9} "
        f"{'discarded':>9} {'failed':>6}  length in steps (mean ± std)"
    )
    failed_total = 0
    for emb in config.embodiments:
        t, tr, va = (summary.stats(emb, k) for k in ("total", "train", "valid"))
        failed_total += t["failed"]
        length = "-" if t["steps_mean"] is None else f"{t['steps_mean']:.1f} ± {t['steps_std']:.1f}"
        typer.echo(
            f"{emb:<12} {t['demos']:>6} {tr['demos']:>6} {va['demos']:>6} {t['attempts']:>9} "
            f"{t['discarded']:>9} {t['failed']:>6}  {length}"
        )
    if failed_total:
        typer.echo(
            f"warning: {failed_total} demos found no solved episode in {s['max_attempts']} "
            f"attempts and were left out (listed in {summary.root / 'failed'})",
            err=True,
        )


def collect(
    embodiments: Annotated[str | None, field_option(C, "embodiments")] = None,
    num_demos: Annotated[int | None, field_option(C, "num_demos")] = None,
    valid_fraction: Annotated[float | None, field_option(C, "valid_fraction")] = None,
    out: Annotated[Path | None, field_option(C, "out", "--out", "-o")] = None,
    seed: Annotated[int | None, field_option(C, "seed")] = None,
    image_size: Annotated[int | None, field_option(C, "image_size")] = None,
    view: Annotated[str | None, field_option(C, "view")] = None,
    variant: Annotated[str | None, field_option(C, "variant")] = None,
    policy: Annotated[str | None, field_option(C, "policy")] = None,
    noise: Annotated[float | None, field_option(C, "noise")] = None,
    max_steps: Annotated[int | None, field_option(C, "max_steps")] = None,
    max_attempts: Annotated[int | None, field_option(C, "max_attempts")] = None,
    after_solved: Annotated[int | None, field_option(C, "after_solved")] = None,
    format: Annotated[str | None, field_option(C, "format")] = None,
    workers: Annotated[int | None, field_option(C, "workers")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help=C.field_help("overwrite"))] = False,
) -> None:
    """Collect demos of each embodiment into a dataset folder (resumable; docs/guide/collect.md).

    Resumes by itself: the same command again keeps the complete demos and makes the
    missing ones (there is no --resume); other settings on the same --out are refused
    unless --overwrite.
    """
    with user_errors():
        config = CollectConfig(
            **given(
                embodiments=embodiments,
                num_demos=num_demos,
                valid_fraction=valid_fraction,
                out=out,
                seed=seed,
                image_size=image_size,
                view=view,
                variant=variant,
                policy=policy,
                noise=noise,
                max_steps=max_steps,
                max_attempts=max_attempts,
                after_solved=after_solved,
                format=format,
                workers=workers,
            ),
            overwrite=overwrite,
        )
        try:  # the checkpoint of a checkpoint policy, found once
            config, checkpoint = resolve_policy(config)
        except XirlError as exc:
            fail(f"invalid --policy {config.policy!r}: {exc}")
        progress = CollectProgress(config, Console(stderr=True))
        try:
            summary = collect_dataset(config, on_event=progress, checkpoint=checkpoint)
        except KeyboardInterrupt:
            progress.stop()
            typer.echo(
                f"interrupted: complete demos are kept in {config.out}; "
                "run the same command again to resume",
                err=True,
            )
            raise typer.Exit(EXIT_INTERRUPTED) from None
        finally:
            progress.stop()
    print_summary(summary, config)
