"""TCN baseline: single-view time-contrastive network (docs/design/baselines.md, "TCN")."""

from __future__ import annotations

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.tcn import tcn_loss


class TCN(Algorithm):
    """One contiguous window of T frames per video; ``tcn_loss`` within each video.

    ``generator`` feeds the negatives' draws (the trainer checkpoints it)."""

    name = "tcn"
    frame_sampler = "window"

    def __init__(
        self,
        *,
        pos_radius: int,
        neg_radius: int,
        num_negatives: int,
        temperature: float,
        margin: float,
        normalize_embeddings: bool,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(generator=generator)
        self.settings = {
            "pos_radius": pos_radius,
            "neg_radius": neg_radius,
            "num_negatives": num_negatives,
            "temperature": temperature,
            "margin": margin,
            "normalize_embeddings": normalize_embeddings,
        }

    def _loss(
        self, embs: torch.Tensor, batch: VideoBatch, features: torch.Tensor | None = None
    ) -> torch.Tensor:
        return tcn_loss(embs, batch.frame_idxs, **self.settings, generator=self.generator)
