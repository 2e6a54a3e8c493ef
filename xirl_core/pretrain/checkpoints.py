"""The checkpoints of a pretraining run, and the one way to load its encoder back.

    {run}/checkpoints/iter_{n:07d}.pt  model, optimiser, iteration, RNG states (torch, no
                               pickle of objects: loaded with weights_only=True); the
                               newest ``keep_checkpoints`` are kept, the last is "latest"
    {run}/checkpoints/best.pt  with early stopping only: the encoder of the lowest
                               valid/loss so far (and its iteration); then the run's model

The run folder's other files (config.yaml, metadata.json, metrics.jsonl) are
``xirl_core.run_folder``'s. Every file is written atomically, so a run killed at any
moment leaves a folder that the next ``pretrain`` call resumes from its last checkpoint.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any

import torch

from xirl_core.checkpoint_files import load_torch_checkpoint
from xirl_core.errors import CorruptCheckpointError, RunError
from xirl_core.folder_kinds import PRETRAINING_RUN
from xirl_core.io import atomic_write_bytes
from xirl_core.models.embedder import Embedder
from xirl_core.pretrain.factory import build_encoder
from xirl_core.run_folder import CHECKPOINT_DIR, CONFIG_FILE, read_config

CHECKPOINT_PATTERN = re.compile(r"iter_(\d+)\.pt")
BEST_CHECKPOINT = "best.pt"


def list_checkpoints(run_dir: Path) -> list[Path]:
    """The run's checkpoints, oldest first (by the iteration in the name)."""
    folder = Path(run_dir) / CHECKPOINT_DIR
    if not folder.is_dir():
        return []
    found = [(m, p) for p in folder.iterdir() if (m := CHECKPOINT_PATTERN.fullmatch(p.name))]
    return [p for m, p in sorted(found, key=lambda item: int(item[0].group(1)))]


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


def _torch_bytes(state: dict[str, Any]) -> bytes:
    buf = io.BytesIO()
    torch.save(state, buf)
    return buf.getvalue()


def save_best(run_dir: Path, state: dict[str, Any]) -> Path:
    """Write ``checkpoints/best.pt`` (``state``: "model", "iteration", "valid_loss")."""
    path = Path(run_dir) / CHECKPOINT_DIR / BEST_CHECKPOINT
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, _torch_bytes(state))
    return path


def save_checkpoint(run_dir: Path, state: dict[str, Any], keep: int = 1) -> Path:
    """Write the checkpoint of ``state["iteration"]``, then drop all but the newest
    ``keep``. ``state`` holds tensors, numbers, strings, lists and dicts only.

    The new file is complete (renamed into place) before any old one goes, so a run
    killed at any moment has a checkpoint to resume from.
    """
    path = Path(run_dir) / CHECKPOINT_DIR / f"iter_{int(state['iteration']):07d}.pt"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, _torch_bytes(state))
    for old in list_checkpoints(run_dir)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def load_checkpoint(
    run_dir: Path, device: str | torch.device = "cpu", path: Path | None = None
) -> dict[str, Any]:
    """The state of checkpoint ``path`` (default: the latest, the one to resume from)."""
    path = latest_checkpoint(run_dir) if path is None else Path(path)
    if path is None:
        raise RunError(f"no checkpoint in {Path(run_dir) / CHECKPOINT_DIR} (run `xirl pretrain`)")
    return load_torch_checkpoint(path, device)


def newest_readable_checkpoint(
    run_dir: Path, device: str | torch.device = "cpu"
) -> tuple[Path, dict[str, Any], list[tuple[Path, str]]] | None:
    """(path, state, skipped) of the newest checkpoint that loads, ``skipped`` the newer
    ones that do not (each with its error); None if the run has no checkpoint.

    A resume falls back past a damaged newest file to the older ones the run keeps
    (``keep_checkpoints``), so one bad file costs the iterations since the one before,
    not the run. Raises ``CorruptCheckpointError`` when none loads."""
    skipped: list[tuple[Path, str]] = []
    for path in reversed(list_checkpoints(run_dir)):
        try:
            return path, load_checkpoint(run_dir, device, path), skipped
        except CorruptCheckpointError as exc:
            skipped.append((path, str(exc)))
    if skipped:
        raise CorruptCheckpointError(
            f"every checkpoint of {run_dir} is corrupt ({skipped[0][1]}); nothing to resume"
        )
    return None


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
