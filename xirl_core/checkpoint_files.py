"""Reading a checkpoint file, the one way every command does it.

A checkpoint that exists but does not load (a copy cut short, a disk that filled,
bytes overwritten) is reported as corrupt by every reader, in the same words, whatever
torch raised for it: a user who meets it in ``visualize reward`` and in ``pretrain
--resume`` reads the same fact, not a hash mismatch in one and a zip error in the
other.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from xirl_core.errors import CorruptCheckpointError, RunError

REASON_CHARS = 160  # torch's messages run long; the start says what failed
UNPICKLER = "WeightsUnpickler error:"  # where torch's detail starts in a weights_only refusal


def load_torch_checkpoint(
    path: Path, map_location: str | torch.device = "cpu", mmap: bool = False
) -> Any:
    """``torch.load(path, weights_only=True)``: tensors and plain values, no pickled
    objects (``mmap``: tensors mapped from the file, not read, for a look at its plain
    values). Raises ``CorruptCheckpointError`` for a file that does not load."""
    path = Path(path)
    try:
        return torch.load(path, map_location=map_location, weights_only=True, mmap=mmap)
    except FileNotFoundError:
        raise RunError(f"checkpoint not found: {path}") from None
    except Exception as exc:  # torch raises several types for a damaged file
        raise CorruptCheckpointError(
            f"checkpoint {path} is corrupt (it does not load: {_reason(exc)})"
        ) from exc


def _reason(exc: Exception) -> str:
    """The part of torch's error that says what is wrong with the file. A file that is
    not tensors and plain values gets torch's own detail only, not its hint to load it
    again with ``weights_only=False`` (running whatever code the file holds)."""
    text = " ".join(str(exc).split())
    if "weights_only" in text:  # torch's refusal of what is not tensors and plain values
        detail = text.partition(UNPICKLER)[2].partition(" Check the documentation")[0]
        return f"not tensors and plain values: {detail.strip() or 'unpickling failed'}"
    return text.partition(". ")[0][:REASON_CHARS] or type(exc).__name__
