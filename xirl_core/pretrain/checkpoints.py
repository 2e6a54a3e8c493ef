"""Writing a pretraining run's checkpoints, and finding the one to resume from.

The names (``iter_{n:07d}.pt``, ``best.pt``) and reading them, for the trainer and for
the commands after it, are ``xirl_core.encoder_runs``'. Every file is written
atomically, so a run killed at any moment leaves a folder that the next ``pretrain``
call resumes from its last checkpoint.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import torch

from xirl_core.encoder_runs import (
    BEST_CHECKPOINT,
    checkpoint_name,
    list_checkpoints,
    load_checkpoint,
)
from xirl_core.errors import CorruptCheckpointError
from xirl_core.io import atomic_write_bytes
from xirl_core.run_folder import CHECKPOINT_DIR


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
    path = Path(run_dir) / CHECKPOINT_DIR / checkpoint_name(state["iteration"])
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, _torch_bytes(state))
    for old in list_checkpoints(run_dir)[:-keep]:
        old.unlink(missing_ok=True)
    return path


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
