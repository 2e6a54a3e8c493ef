"""``xirl train-rl``: SAC on one body with the env's or a learned reward (docs/guide/train-rl.md).

Settings are layered as in ``xirl pretrain``: the preset (``paper`` with a CUDA GPU,
``cpu`` without; paper also sets the paper's steps for the embodiment), ``--config
FILE.yaml``, the shorthand flags, then ``--set key=value``. ``--reward ALGO`` takes the
reward of the pretraining run ``xirl pretrain --holdout EMB --algo ALGO`` wrote, unless
``--pretrained`` names another.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from xirl_cli.errors import fail, user_errors
from xirl_cli.interrupts import interruptible
from xirl_cli.layered import resolve_command_config
from xirl_cli.options import ConfigFileOption, LayeredDeviceOption, ResumeOption, SetOption
from xirl_cli.progress import RunProgress
from xirl_cli.resume import refuse_existing, resume_base
from xirl_core.config.algorithms import ALGORITHM_SETTINGS
from xirl_core.config.fields import EMBODIMENTS
from xirl_core.config.pretrain import default_preset
from xirl_core.config.rl import (
    BUILT_IN_REWARDS,
    PAPER_STEPS,
    REWARD_KIND_NAMES,
    RL_PRESETS,
    RLConfig,
    rl_preset_layer,
)
from xirl_core.folder_kinds import RL_RUN
from xirl_core.folder_lock import check_unlocked
from xirl_core.run_folder import read_metrics
from xirl_core.run_names import rl_run_name

# What --reward takes: the kinds that need no model, or an algorithm's learned reward.
REWARD_HELP = (
    f"{REWARD_KIND_NAMES.spoken(None, names=BUILT_IN_REWARDS)}, or an algorithm "
    f"({', '.join(ALGORITHM_SETTINGS.primary_names())}) whose pretraining run gives the "
    "learned reward"
)


def field_default(name: str) -> str:
    """An RLConfig field's default, as its option's help shows it."""
    return str(RLConfig.model_fields[name].default)


def preset_steps() -> str:
    """The default of --steps: the paper's budget of each embodiment, in both presets."""
    steps = ", ".join(f"{emb} {n}" for emb, n in PAPER_STEPS.items())
    return f"the preset's, by embodiment: {steps}"


def preset_episodes() -> str:
    each = ", ".join(f"{name} {RL_PRESETS[name]['eval_episodes']}" for name in RL_PRESETS.names())
    return f"the preset's: {each}"


def default_out(reward: str, embodiment: str, seed: int) -> Path:
    """``runs/rl/{reward}-{embodiment}-s{seed}``, e.g. runs/rl/tcc-gripper-s0."""
    return Path("runs/rl") / rl_run_name(reward, embodiment, seed)


class RLProgress:
    """Progress over env steps: the latest evaluation success, steps/s."""

    def __init__(self, total: int, console: Console) -> None:
        self.bar = RunProgress(console, ("success",))
        self.bar.add("train-rl", total, unit="steps")

    def __call__(self, record: dict[str, Any]) -> None:
        fields: dict[str, str] = {}
        if "eval/success" in record:
            fields["success"] = f"success {record['eval/success']:.2f}"
        self.bar.update("train-rl", record["step"], **fields)


def train_rl(
    embodiment: Annotated[
        str | None,
        typer.Option(
            help=f"Embodiment that learns: {', '.join(EMBODIMENTS)} (required unless --resume)."
        ),
    ] = None,
    reward: Annotated[
        str | None,
        typer.Option(help=f"{REWARD_HELP} (default: env)."),
    ] = None,
    pretrained: Annotated[
        Path | None,
        typer.Option(
            help="Pretraining run of the learned reward (default: "
            "runs/pretrain/{reward}-holdout-{embodiment})."
        ),
    ] = None,
    env_reward_weight: Annotated[
        float | None,
        typer.Option(
            help="Add this times the sparse env reward to a learned one (default: 0, the "
            "learned reward alone)."
        ),
    ] = None,
    seed: Annotated[
        int | None,
        typer.Option(
            help=f"Seed of envs, networks and sampling (default: {field_default('seed')})."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Run folder (default: runs/rl/{reward}-{emb}-s{seed})."),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(help=f"{RL_PRESETS.spoken()} (default: paper with a CUDA GPU, cpu without)."),
    ] = None,
    config_file: ConfigFileOption = None,
    sets: SetOption = None,
    steps: Annotated[
        int | None, typer.Option(help=f"Env transitions in all (default: {preset_steps()}).")
    ] = None,
    eval_every: Annotated[
        int | None,
        typer.Option(
            help=f"Evaluate every N transitions (default: {field_default('eval_every')})."
        ),
    ] = None,
    eval_episodes: Annotated[
        int | None,
        typer.Option(help=f"Episodes per evaluation (default: {preset_episodes()})."),
    ] = None,
    device: LayeredDeviceOption = None,
    resume: ResumeOption = False,
) -> None:
    """Train a SAC policy on X-MAGICAL with the env's or a learned reward, resumably.

    Defaults marked "the preset's" come from --preset. A run folder that holds a run is
    refused: --resume --out RUN continues it from its last checkpoint, with the
    settings of its config.yaml (a rerun does not resume by itself).
    """
    console = Console(stderr=True)
    with user_errors(as_settings=True):
        config = resolve_config(
            embodiment, reward, pretrained, env_reward_weight, seed, out, preset, config_file,
            sets or [], steps, eval_every, eval_episodes, device, resume,
        )  # fmt: skip
        name = reward or "env"
        run_dir = out if out is not None else default_out(name, config.embodiment, config.seed)
        # A run in progress is named first: --resume would be refused as well.
        check_unlocked(run_dir, "train-rl")
        refuse_existing(run_dir, resume)
        from xirl_core.rl import train_sac  # torch loads only now

        def started() -> None:  # once train_sac's checks passed: a refusal is its line only
            shown = f"{config.embodiment}, reward {config.reward}, {config.steps} steps"
            typer.echo(f"run: {run_dir}  ({shown}, preset {config.preset or 'none'})", err=True)

        progress = RLProgress(config.steps, console)
        with interruptible("train-rl", run_dir, progress.bar):
            train_sac(
                config, run_dir, on_log=progress, on_start=started,
                on_note=lambda text: typer.echo(text, err=True),
            )  # fmt: skip
    print_summary(run_dir)


def resolve_config(
    embodiment: str | None,
    reward: str | None,
    pretrained: Path | None,
    env_reward_weight: float | None,
    seed: int | None,
    out: Path | None,
    preset: str | None,
    config_file: Path | None,
    sets: list[str],
    steps: int | None,
    eval_every: int | None,
    eval_episodes: int | None,
    device: str | None,
    resume: bool,
) -> RLConfig:
    """Preset (or the resumed run's config), file, flags, then --set. A config file may
    name the embodiment and the reward (in RLConfig's terms) in place of the flags."""

    def preset_layer(named: Mapping[str, Any]) -> dict[str, Any]:
        if named.get("embodiment") is None:
            fail(f"--embodiment is required ({', '.join(EMBODIMENTS)})")
        return rl_preset_layer(preset or default_preset(), named["embodiment"])

    def reward_settings(base: Mapping[str, Any], named: Mapping[str, Any]) -> dict[str, Any]:
        """--reward's settings; none where a resumed run or the file keeps its own."""
        if reward is None and (resume or "reward" in named):
            return {}
        from xirl_core.rl.reward_choice import reward_layer

        emb = named.get("embodiment") or base.get("embodiment")
        return reward_layer(reward or "env", emb, pretrained, env_reward_weight)

    flags = {
        "embodiment": embodiment,
        "seed": seed,
        "steps": steps,
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
        "device": device,
    }
    return resolve_command_config(
        RLConfig, preset=preset_layer, resumed=resume_base(out, preset, RL_RUN) if resume else None,
        config_file=config_file, flags=flags, sets=sets, implied=reward_settings,
    )  # fmt: skip


def print_summary(run_dir: Path) -> None:
    evals = [r for r in read_metrics(run_dir) if "eval/success" in r]
    typer.echo(f"run folder: {run_dir}")
    if evals:
        best = max(evals, key=lambda r: r["eval/success"])
        last = evals[-1]
        typer.echo(
            f"final eval success {last['eval/success']:.3f} at step {last['step']} "
            f"(best {best['eval/success']:.3f} at step {best['step']})"
        )
