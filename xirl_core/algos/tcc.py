"""TCC (XIRL's representation): uniform frames, deterministic cycle-consistency loss."""

from __future__ import annotations

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.tcc import TCCOptions, tcc_loss


class TCC(Algorithm):
    """Spec: "TCC loss (deterministic, the X-MAGICAL setting)"."""

    name = "tcc"
    frame_sampler = "uniform"

    def __init__(self, options: TCCOptions) -> None:
        self.options = options

    def _loss(self, embs: torch.Tensor, batch: VideoBatch) -> torch.Tensor:
        return tcc_loss(embs, batch.frame_idxs, batch.num_frames, self.options)
