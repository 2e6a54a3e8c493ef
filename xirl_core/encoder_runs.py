"""A pretraining run as the commands after it use it: which checkpoint is its model, and
the one way to load its encoder back (``load_embedder``).

    {run}/checkpoints/iter_{n:07d}.pt  model, optimiser, iteration, RNG states (torch, no
                               pickle of objects: loaded with weights_only=True); the
                               newest ``keep_checkpoints`` are kept, the last is "latest"
    {run}/checkpoints/best.pt  with early stopping only: the encoder of the lowest
                               valid/loss so far (and its iteration); then the run's model

The reward, evaluation, the plots and RL read runs through this module, which imports
nothing of the trainer (``xirl_core.pretrain``, which writes these files:
``pretrain/checkpoints.py``). The run folder's other files are
``xirl_core.run_folder``'s.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import torch
from torch import nn

from xirl_core.checkpoint_files import load_torch_checkpoint
from xirl_core.config.pretrain import ModelConfig
from xirl_core.errors import CorruptCheckpointError, RunError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.models.embedder import Embedder
from xirl_core.models.encoders import ENCODERS
from xirl_core.run_folder import CHECKPOINT_DIR, CONFIG_FILE, read_config

CHECKPOINT_PATTERN = re.compile(r"iter_(\d+)\.pt")
BEST_CHECKPOINT = "best.pt"


def checkpoint_name(iteration: int) -> str:
    """The file name of the checkpoint at ``iteration`` (``CHECKPOINT_PATTERN``'s)."""
    return f"iter_{int(iteration):07d}.pt"


def list_checkpoints(run_dir: Path) -> list[Path]:
    """The run's checkpoints, oldest first (by the iteration in the name)."""
    folder = Path(run_dir) / CHECKPOINT_DIR
    if not folder.is_dir():
        return []
    found = [(m, p) for p in folder.iterdir() if (m := CHECKPOINT_PATTERN.fullmatch(p.name))]
    return [p for m, p in sorted(found, key=lambda item: int(item[0].group(1)))]


def checkpoint_at(run_dir: Path, iteration: int) -> Path:
    """The kept checkpoint of ``iteration``; RunError naming the kept ones if there is none."""
    path = Path(run_dir) / CHECKPOINT_DIR / checkpoint_name(iteration)
    if not path.is_file():
        found = list_checkpoints(run_dir)  # iter_*.pt only, so each name matches
        kept = [str(int(CHECKPOINT_PATTERN.fullmatch(p.name).group(1))) for p in found]
        has = ", ".join(kept) if kept else "none"
        raise RunError(f"{run_dir} has no checkpoint of iteration {iteration} (kept: {has})")
    return path


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The newest checkpoint: the one a resume continues from and the reward uses."""
    found = list_checkpoints(run_dir)
    return found[-1] if found else None


def best_checkpoint(run_dir: Path) -> Path | None:
    """The early-stopping run's best weights, if it has any."""
    path = Path(run_dir) / CHECKPOINT_DIR / BEST_CHECKPOINT
    return path if path.is_file() else None


def model_checkpoint(run_dir: Path) -> Path | None:
    """The checkpoint that is the run's model (goal, reward, evaluation): the best one of
    an early-stopping run, else the latest. Resuming always starts from the latest."""
    return best_checkpoint(run_dir) or latest_checkpoint(run_dir)


def load_checkpoint(
    run_dir: Path, device: str | torch.device = "cpu", path: Path | None = None
) -> dict[str, Any]:
    """The state of checkpoint ``path`` (default: the latest, the one to resume from)."""
    path = latest_checkpoint(run_dir) if path is None else Path(path)
    if path is None:
        raise RunError(f"no checkpoint in {Path(run_dir) / CHECKPOINT_DIR} (run `xirl pretrain`)")
    return load_torch_checkpoint(path, device)


def build_encoder(model: ModelConfig) -> nn.Module:
    """The encoder with random weights (``width``/``depth`` None: the encoder's own)."""
    sizes = {k: v for k, v in (("width", model.width), ("depth", model.depth)) if v is not None}
    return ENCODERS[model.encoder](embedding_dim=model.embedding_dim, **sizes)


def load_embedder(
    run_dir: Path, device: str | torch.device = "cpu", checkpoint: Path | None = None
) -> Embedder:
    """The run's encoder with the weights of ``checkpoint`` (default: the run's model,
    ``model_checkpoint``), in eval mode, at its input size."""
    config = read_config(run_dir, PRETRAINING_RUN)
    if checkpoint is None:
        checkpoint = model_checkpoint(run_dir)
    try:
        state = load_checkpoint(run_dir, device="cpu", path=checkpoint)
    except CorruptCheckpointError as exc:
        older = [p for p in list_checkpoints(run_dir) if p != checkpoint]
        if not older:
            raise
        raise CorruptCheckpointError(
            f"{exc}; `xirl pretrain --resume --out {run_dir}` redoes it from the newest "
            "checkpoint that loads"
        ) from exc
    encoder = build_encoder(config.model)
    try:
        encoder.load_state_dict(state["model"])
    except (KeyError, RuntimeError) as exc:
        raise RunError(f"checkpoint of {run_dir} does not fit its {CONFIG_FILE}: {exc}") from exc
    return Embedder(encoder, config.data.image_size, device)
