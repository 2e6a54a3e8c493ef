"""``checkpoints/`` of an RL run: ``latest.pt``, ``previous.pt`` and the replay buffers
they name.

A checkpoint (torch, tensors and plain values only, loaded with ``weights_only=True``)
holds the networks, the optimisers, the temperature, the counters and the RNG states.
The replay buffer is a folder ``buffer-<env_steps>-<token>/`` of ``.npy`` files: ``.npy`` loads
without pickle and is as large as the buffer's filled rows (about 400 bytes a
transition for 48-dim observations). Two saves are kept, so a newest checkpoint that
turns out corrupt (a disk that filled, a copy cut short) costs one checkpoint interval,
not the run. Order of a save, so a crash at any point leaves a consistent pair: the
buffer folder is written under a temporary name and renamed; the new checkpoint is
written to a temporary file; ``latest.pt`` becomes ``previous.pt`` and the new file
``latest.pt`` (two renames: between them only ``previous.pt`` exists, which a resume
reads); then the buffer folders neither names are deleted.
"""

from __future__ import annotations

import io
import os
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from xirl_core.checkpoint_files import load_torch_checkpoint
from xirl_core.errors import CorruptCheckpointError, XirlError
from xirl_core.io import is_temp_name, temp_sibling, write_synced
from xirl_core.rl.buffer import ReplayBuffer

LATEST = "latest.pt"
PREVIOUS = "previous.pt"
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
    latest, previous = folder / LATEST, folder / PREVIOUS
    staged = temp_sibling(latest)
    try:
        write_synced(staged, buf.getvalue())
        if latest.exists():
            os.replace(latest, previous)
        os.replace(staged, latest)
    except OSError:  # no space, no permission: the old pair stays, this buffer goes
        shutil.rmtree(final, ignore_errors=True)
        raise
    finally:
        staged.unlink(missing_ok=True)
    remove_stale_buffers(folder, *_named_buffers(folder))


def _named_buffers(folder: Path) -> list[str]:
    """The buffer folders the checkpoints of ``folder`` name (a corrupt one names none).
    Memory-mapped: only the name is read, not the networks and optimisers."""
    names = []
    for path in (folder / LATEST, folder / PREVIOUS):
        try:
            names.append(_read_state(path, mmap=True)["buffer_dir"])
        except (XirlError, FileNotFoundError):
            pass
    return names


def remove_stale_buffers(folder: Path, *kept: str) -> None:
    """Delete the buffer folders (and temporary ones) of ``folder`` but ``kept``, those the
    checkpoints name: the ones of older saves, and one a save killed before it wrote its
    checkpoint left behind (``load_checkpoint`` calls it for the trainer, which holds the
    folder)."""
    for old in Path(folder).iterdir():
        stale = old.name.startswith(BUFFER_PREFIX) and old.name not in kept
        if old.is_dir() and (stale or is_temp_name(old.name)):
            shutil.rmtree(old, ignore_errors=True)
        elif old.is_file() and is_temp_name(old.name):
            old.unlink(missing_ok=True)


@dataclass
class Restored:
    """What ``load_checkpoint`` found: the state and buffer of ``path``, and the newer
    checkpoints it passed over as corrupt, each with why."""

    state: dict[str, Any]
    buffer: ReplayBuffer
    path: Path
    skipped: list[tuple[Path, str]] = field(default_factory=list)


def _read_state(path: Path, mmap: bool = False) -> dict[str, Any]:
    state = load_torch_checkpoint(path, mmap=mmap)
    if not isinstance(state, dict) or not isinstance(state.get("buffer_dir"), str):
        raise CorruptCheckpointError(f"checkpoint {path} is corrupt (it names no replay buffer)")
    return state


def load_checkpoint(folder: Path) -> Restored | None:
    """The newest checkpoint of ``folder`` that loads with its buffer; None if there is
    none. A corrupt ``latest.pt`` is passed over for ``previous.pt`` (``Restored.skipped``
    says so) and replaced by it, so the next save keeps a good pair; every checkpoint
    corrupt is a ``CorruptCheckpointError`` naming them. For the trainer resuming in
    ``folder`` only: it deletes the buffer folders no kept checkpoint names."""
    folder = Path(folder)
    found = [p for p in (folder / LATEST, folder / PREVIOUS) if p.exists()]
    if not found:
        return None
    skipped: list[tuple[Path, str]] = []
    for path in found:
        try:
            state = _read_state(path)
            buffer = ReplayBuffer.load(folder / state["buffer_dir"])
        except XirlError as exc:  # a corrupt file, or a buffer that does not read
            skipped.append((path, str(exc)))
            continue
        if path.name == PREVIOUS and skipped:  # the good one takes the corrupt one's place
            os.replace(path, folder / LATEST)
            path = folder / LATEST
        remove_stale_buffers(folder, *_named_buffers(folder))
        return Restored(state, buffer, path, skipped)
    if len(skipped) == 1:
        raise CorruptCheckpointError(skipped[0][1])
    reasons = "; ".join(reason for _, reason in skipped)
    raise CorruptCheckpointError(f"every checkpoint of {folder} is corrupt: {reasons}")
