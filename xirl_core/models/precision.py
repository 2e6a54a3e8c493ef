"""Running an encoder fast without changing what it computes more than rounding does.

On a CPU with bf16 matrix units (AMX), convolutions under bf16 autocast run several
times faster than in fp32, and channels-last is the memory layout oneDNN's kernels
want. ``FastEncoder`` applies both around any encoder's forward and hands back fp32
embeddings, so losses (TCC's softmaxes over small squared distances are sensitive to
rounding) and everything after them stay in fp32. The wrapped encoder keeps its own
parameters and state dict; checkpoints never see the wrapper.
"""

from __future__ import annotations

import functools
from pathlib import Path

import torch
from torch import nn

from xirl_core.registry import Registry

PRECISIONS = Registry.of_names("precision", ("auto", "fp32", "bf16"))


@functools.cache
def cpu_has_bf16_units() -> bool:
    """AMX or AVX512-BF16 in /proc/cpuinfo: where bf16 autocast pays on a CPU."""
    try:
        flags = Path("/proc/cpuinfo").read_text(encoding="utf-8")
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def resolve_precision(name: str, device: torch.device) -> str:
    """``auto`` -> bf16 on a CPU with bf16 units, fp32 elsewhere (a GPU keeps the
    reference's fp32 unless asked); ``bf16`` on a CPU without them still works, slowly."""
    PRECISIONS.canonical(name)  # refuses an unknown one
    if name == "auto":
        return "bf16" if device.type == "cpu" and cpu_has_bf16_units() else "fp32"
    return name


class FastEncoder(nn.Module):
    """``encoder`` under bf16 autocast and/or channels-last; outputs fp32."""

    def __init__(self, encoder: nn.Module, precision: str, channels_last: bool) -> None:
        super().__init__()
        self.encoder = encoder
        self.bf16 = precision == "bf16"
        self.channels_last = channels_last
        if channels_last:
            encoder.to(memory_format=torch.channels_last)

    @property
    def embedding_dim(self) -> int:
        return int(self.encoder.embedding_dim)

    @property
    def feature_dim(self) -> int:
        return int(self.encoder.feature_dim)

    @property
    def stage_channels(self) -> tuple[int, ...]:
        return tuple(self.encoder.stage_channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            out = self.encoder(self._layout(x))
        return out.float()

    def forward_with_features(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The encoder's (embeddings, pooled features), both fp32."""
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            embs, features = self.encoder.forward_with_features(self._layout(x))
        return embs.float(), features.float()

    def forward_with_feature_maps(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The encoder's embeddings (fp32) and stage maps, left in the precision they
        were computed in (bf16 under autocast) and their layout: a decoder on them (the
        LIFS U-Net) then runs in that precision too, where it costs 2x less than fp32."""
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            embs, maps = self.encoder.forward_with_feature_maps(self._layout(x))
        return embs.float(), list(maps)

    def _layout(self, x: torch.Tensor) -> torch.Tensor:
        return x.contiguous(memory_format=torch.channels_last) if self.channels_last else x
