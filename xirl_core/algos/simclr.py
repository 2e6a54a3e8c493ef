"""SimCLR baseline: contrastive pretraining on the demo frames (the paper's appendix).

Each sampled frame is augmented twice, independently and per frame (not per video:
the two views of a frame must differ, and the frames of a video need not agree); the
NT-Xent loss makes the two views of a frame each other's nearest embedding among all
2 B T of the batch. The loss acts on the encoder's embedding, the one the reward uses
(no extra projection head).
"""

from __future__ import annotations

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.simclr import nt_xent_loss


class SimCLR(Algorithm):
    name = "simclr"
    frame_sampler = "uniform"
    second_view = True
    augment_per_frame = True

    def __init__(self, *, temperature: float, generator: torch.Generator | None = None) -> None:
        super().__init__(generator=generator)
        self.temperature = temperature

    def _loss(
        self, embs: torch.Tensor, batch: VideoBatch, features: torch.Tensor | None = None
    ) -> torch.Tensor:
        first, second = embs.flatten(0, 1).chunk(2)  # rows B.. of embs: the second view
        return nt_xent_loss(first, second, self.temperature)
