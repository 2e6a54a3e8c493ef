"""``xirl pretrain``: learn an image encoder from demo videos (see docs/guide/pretrain.md).

Settings come in layers, later ones winning: the preset (``paper`` with a CUDA GPU,
``cpu`` without), ``--config FILE.yaml``, the shorthand flags, then each ``--set
key=value``. ``--resume`` starts from the run folder's own config.yaml instead of a
preset, so a killed run continues as it was started.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from xirl_cli.errors import user_errors
from xirl_cli.interrupts import interruptible
from xirl_cli.layered import resolve_command_config
from xirl_cli.options import ConfigFileOption, LayeredDeviceOption, ResumeOption, SetOption
from xirl_cli.progress import RunProgress
from xirl_cli.resume import refuse_existing, resume_base
from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.config.pretrain import (
    PRETRAIN_PRESETS,
    PretrainConfig,
    TrainConfig,
    default_preset,
    pretrain_preset,
)
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.run_folder import read_metadata, read_metrics
from xirl_core.run_names import pretrain_run_name


def preset_iterations() -> str:
    """The default of --max-iters, each preset's (the algorithms' own are in the docs)."""
    default = TrainConfig.model_fields["max_iters"].default
    each = ", ".join(
        f"{name} {PRETRAIN_PRESETS[name].get('train', {}).get('max_iters', default)}"
        for name in PRETRAIN_PRESETS.names()
    )
    return f"the preset's: {each}; some algorithms differ, docs/design/baselines.md"


def default_out(config: PretrainConfig) -> Path:
    """``runs/pretrain/{algo}-holdout-{emb}``, ``-same-{embs}``, or ``-all``."""
    data = config.data
    return Path("runs/pretrain") / pretrain_run_name(config.algo, data.holdout, data.embodiments)


class PretrainProgress:
    """Progress over iterations: loss, the latest validation, iterations/s."""

    def __init__(self, config: PretrainConfig, console: Console) -> None:
        self.holdout = config.data.holdout
        self.bar = RunProgress(console, ("loss", "valid"))
        self.bar.add("pretrain", config.train.max_iters, unit="it")

    def __call__(self, record: dict[str, Any]) -> None:
        fields: dict[str, str] = {}
        if "train/loss" in record:
            fields["loss"] = f"loss {record['train/loss']:.4f}"
        if any(k.startswith("valid/") for k in record):
            fields["valid"] = self.describe_valid(record)
        self.bar.update("pretrain", record["iter"], **fields)

    def describe_valid(self, record: dict[str, Any]) -> str:
        parts = []
        if "valid/loss" in record:
            parts.append(f"valid {record['valid/loss']:.4f}")
        if self.holdout and f"valid/tau_cross/{self.holdout}" in record:
            tau = record[f"valid/tau_cross/{self.holdout}"]
            parts.append(f"cross-body tau {self.holdout} {tau:.3f}")
        return " ".join(parts)


def resolve_config(
    preset: str | None,
    config_file: Path | None,
    flags: dict[str, Any],
    sets: list[str],
    resume_from: Path | None,
) -> PretrainConfig:
    """The layers in order: preset (or the resumed run's config), file, flags, --set;
    the preset is the one of the algorithm the file or the flags name."""

    def preset_layer(named: Mapping[str, Any]) -> dict[str, Any]:
        return pretrain_preset(preset or default_preset(), str(named.get("algo", "tcc")))

    return resolve_command_config(
        PretrainConfig, preset=preset_layer, resumed=resume_from, config_file=config_file,
        flags=flags, sets=sets,
    )  # fmt: skip


def shorthand_flags(
    data: Path | None,
    holdout: str | None,
    embodiments: str | None,
    algo: str | None,
    max_iters: int | None,
    device: str | None,
) -> dict[str, Any]:
    """The flags by the dotted keys they set (None: left out, changes nothing)."""
    return {
        "data.root": str(data) if data is not None else None,
        "data.holdout": holdout or None,
        "data.embodiments": embodiments or None,
        "algo": algo,
        "train.max_iters": max_iters,
        "train.device": device,
    }


def pretrain(
    data: Annotated[
        Path | None,
        typer.Option("--data", help="Dataset folder (default: data/xmagical)."),
    ] = None,
    holdout: Annotated[
        str | None,
        typer.Option(
            help="Embodiment left out: train on all the others (cross-embodiment) (default: none)."
        ),
    ] = None,
    embodiments: Annotated[
        str | None,
        typer.Option(
            help="Train on these embodiments only, comma-separated (same-embodiment) "
            "(default: every one in the dataset but --holdout)."
        ),
    ] = None,
    algo: Annotated[
        str | None,
        typer.Option(
            help=f"Representation algorithm: {ALGORITHM_SETTINGS.spoken()} (the paper's "
            "baselines; docs/design/baselines.md) (default: tcc)."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Run folder (default: runs/pretrain/{algo}-holdout-{emb})."
        ),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(
            help=f"{PRETRAIN_PRESETS.spoken()} (default: paper with a CUDA GPU, cpu without)."
        ),
    ] = None,
    config_file: ConfigFileOption = None,
    sets: SetOption = None,
    max_iters: Annotated[
        int | None,
        typer.Option(help=f"Training iterations in total (default: {preset_iterations()})."),
    ] = None,
    device: LayeredDeviceOption = None,
    resume: ResumeOption = False,
) -> None:
    """Pretrain an encoder on demo videos (TCC or a baseline), resumably; writes a run folder.

    Defaults marked "the preset's" come from --preset. A run folder that holds a run is
    refused: --resume --out RUN continues it from its last checkpoint, with the
    settings of its config.yaml (a rerun does not resume by itself).
    """
    console = Console(stderr=True)
    with user_errors(as_settings=True):
        flags = shorthand_flags(data, holdout, embodiments, algo, max_iters, device)
        resume_from = resume_base(out, preset, PRETRAINING_RUN) if resume else None
        config = resolve_config(preset, config_file, flags, sets or [], resume_from)
        run_dir = out if out is not None else default_out(config)
        refuse_existing(run_dir, resume)
        progress = PretrainProgress(config, console)
        from xirl_core.pretrain import pretrain as run_pretrain  # torch loads only now

        # Once the cheap checks passed (a refused run prints its error only), before the
        # frames are decoded: slow on a large dataset, so the user sees what is under way;
        # a corrupt frame then ends it with its error line, the folder left unmade.
        def started() -> None:
            typer.echo(f"run: {run_dir}  (preset {config.preset or 'none'})", err=True)

        def note(text: str) -> None:
            progress.bar.print(text)

        with interruptible("pretrain", run_dir, progress.bar):
            run_pretrain(config, run_dir, on_log=progress, on_note=note, on_start=started)
    print_summary(run_dir, config)


def print_summary(run_dir: Path, config: PretrainConfig) -> None:
    """The last validation figures, the warning of a run that is not learning, and the
    next command."""
    from xirl_core.pretrain.learning_check import warning_line  # torch loads only now

    evals = [r for r in read_metrics(run_dir) if any(k.startswith("valid/") for k in r)]
    typer.echo(f"run folder: {run_dir}")
    if evals:
        last = evals[-1]
        typer.echo(f"validation at iteration {last['iter']}:")
        embodiments = sorted({k.split("/")[-1] for k in last if k.count("/") == 2})
        typer.echo(f"  {'embodiment':<12} {'loss':>8} {'tau':>7} {'tau cross':>10}")
        for emb in embodiments:
            mark = " (held out)" if emb == config.data.holdout else ""
            cells = [
                last.get(f"valid/loss/{emb}"),
                last.get(f"valid/tau/{emb}"),
                last.get(f"valid/tau_cross/{emb}"),
            ]
            shown = [f"{c:.4f}" if c is not None else "-" for c in cells]
            typer.echo(f"  {emb:<12} {shown[0]:>8} {shown[1]:>7} {shown[2]:>10}{mark}")
    verdict = read_metadata(run_dir, PRETRAINING_RUN).get("learning_check")
    if verdict and not verdict["learning"]:
        typer.echo(warning_line(verdict["iteration"], verdict["reason"]))
    typer.echo(f"next: xirl embed-goal {run_dir}")
