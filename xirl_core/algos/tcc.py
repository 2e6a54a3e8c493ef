"""TCC (XIRL's representation): uniform frames, cycle-consistency loss."""

from __future__ import annotations

from dataclasses import asdict

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.tcc import TCCOptions, tcc_loss


class TCC(Algorithm):
    """Spec: "TCC loss" (deterministic by default, the X-MAGICAL setting).

    ``generator`` feeds the cycle draws of stochastic matching (``None``: torch's
    global generator); it is kept here, not in ``TCCOptions``, because it is state
    that advances with every batch, not a setting."""

    name = "tcc"
    frame_sampler = "uniform"

    def __init__(self, options: TCCOptions, generator: torch.Generator | None = None) -> None:
        self.options = options
        self.generator = generator

    def _loss(self, embs: torch.Tensor, batch: VideoBatch) -> torch.Tensor:
        return tcc_loss(
            embs,
            batch.frame_idxs,
            batch.num_frames,
            **asdict(self.options),
            generator=self.generator,
        )
