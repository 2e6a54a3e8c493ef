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

from xirl_core.errors import XirlError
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
    atomic_write_bytes(folder / LATEST, buf.getvalue())
    for old in folder.iterdir():
        stale = old.name.startswith(BUFFER_PREFIX) and old.name != name
        if old.is_dir() and (stale or is_temp_name(old.name)):
            shutil.rmtree(old, ignore_errors=True)


def load_checkpoint(folder: Path) -> tuple[dict[str, Any], ReplayBuffer] | None:
    """(state, buffer) of the last save in ``folder``; None if there is none."""
    path = Path(folder) / LATEST
    if not path.exists():
        return None
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a damaged file
        raise XirlError(f"cannot read checkpoint {path}: {exc}") from exc
    buffer = ReplayBuffer.load(Path(folder) / state["buffer_dir"])
    return state, buffer
