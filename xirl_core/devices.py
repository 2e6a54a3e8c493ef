"""Turning a config's device name into a torch device, the same way for every command."""

from __future__ import annotations

import torch

from xirl_core.errors import XirlError


def resolve_device(name: str) -> torch.device:
    """``auto`` -> cuda when torch sees a GPU, else cpu; ``cuda`` without one fails."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise XirlError("device 'cuda' requested but torch sees no CUDA GPU; allowed: cpu, auto")
    return torch.device(name)
