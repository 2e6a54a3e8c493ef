"""``checkpoints/`` of an RL run: ``latest.pt`` and the replay buffer it names.

``latest.pt`` (torch, tensors and plain values only, loaded with ``weights_only=True``)
holds the networks, the optimisers, the temperature, the counters and the RNG states.
The replay buffer is a folder ``buffer-<env_steps>-<token>/`` of ``.npy`` files: ``.npy`` loads
without pickle and is as large as the buffer's filled rows (about 400 bytes a
transition for 48-dim observations). Order of a save, so a crash at any point leaves a
consistent pair: the buffer folder is written under a temporary name and renamed;
then ``latest.pt`` is written atomically, naming that folder; then older buffer
folders are deleted.
"""

from __future__ import annotations

import io
import secrets
import shutil
from pathlib import Path
from typing import Any

import torch

from xirl_core.checkpoint_files import load_torch_checkpoint
from xirl_core.errors import CorruptCheckpointError
from xirl_core.io import atomic_write_bytes, is_temp_name, temp_sibling
from xirl_core.rl.buffer import ReplayBuffer

LATEST = "latest.pt"
BUFFER_PREFIX = "buffer-"


def save_checkpoint(folder: Path, state: dict[str, Any], buffer: ReplayBuffer, tag: int) -> None:
    """Write ``buffer`` as ``buffer-<tag>-<token>/`` and ``state`` (plus that name) as latest.pt."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    # A fresh name each save, so the folder latest.pt names is never touched.
    name = f"{BUFFER_PREFIX}{tag}-{secrets.token_hex(4)}"
    final = folder / name
    tmp = temp_sibling(final)
    try:
        buffer.save(tmp)
        tmp.replace(final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    buf = io.BytesIO()
    torch.save({**state, "buffer_dir": name}, buf)
    try:
        atomic_write_bytes(folder / LATEST, buf.getvalue())
    except OSError:  # no space, no permission: the old pair stays, this buffer goes
        shutil.rmtree(final, ignore_errors=True)
        raise
    remove_stale_buffers(folder, name)


def remove_stale_buffers(folder: Path, kept: str) -> None:
    """Delete the buffer folders (and temporary ones) of ``folder`` but ``kept``, the one
    latest.pt names: those of older saves, and one a save killed before it wrote
    latest.pt left behind (``load_checkpoint`` calls it for the trainer, which holds the
    folder)."""
    for old in Path(folder).iterdir():
        stale = old.name.startswith(BUFFER_PREFIX) and old.name != kept
        if old.is_dir() and (stale or is_temp_name(old.name)):
            shutil.rmtree(old, ignore_errors=True)


def load_checkpoint(folder: Path) -> tuple[dict[str, Any], ReplayBuffer] | None:
    """(state, buffer) of the last save in ``folder``, the buffer folders it does not name
    deleted; None if there is none. For the trainer resuming in ``folder`` only."""
    path = Path(folder) / LATEST
    if not path.exists():
        return None
    state = load_torch_checkpoint(path)
    if not isinstance(state, dict) or not isinstance(state.get("buffer_dir"), str):
        raise CorruptCheckpointError(f"checkpoint {path} is corrupt (it names no replay buffer)")
    buffer = ReplayBuffer.load(Path(folder) / state["buffer_dir"])
    remove_stale_buffers(folder, state["buffer_dir"])
    return state, buffer
