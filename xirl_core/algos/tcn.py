"""TCN baseline: single-view time-contrastive network (docs/design/baselines.md, "TCN")."""

from __future__ import annotations

import torch
from pydantic import Field, model_validator

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.config.pretrain import LossConfig
from xirl_core.losses.tcn import tcn_loss


class TCNLossConfig(LossConfig):
    """Positives within ``pos_radius`` frames, negatives beyond ``neg_radius`` (reference)."""

    pos_radius: int = Field(
        1, ge=1, description="Positives: frames at most this far (reference: 1)."
    )
    neg_radius: int = Field(
        4, ge=1, description="Negatives: frames more than this far away (reference: 4)."
    )
    num_negatives: int = Field(
        2, ge=1, le=64, description="Negatives drawn per anchor frame (reference: 2)."
    )
    # The reference's fixed value; the paper's text learns it (docs/design/baselines.md).
    temperature: float = Field(
        0.1, gt=0.0, description="d = squared L2 distance / temperature (reference: 0.1)."
    )
    margin: float = Field(
        1.0, gt=0.0, description="Negatives: max(0, margin - d)^2 (reference: 1)."
    )
    normalize_embeddings: bool = Field(
        True, description="Unit-normalise embeddings inside the loss (reference: yes)."
    )

    @model_validator(mode="after")
    def _negatives_beyond_positives(self) -> TCNLossConfig:
        if self.neg_radius < self.pos_radius:
            raise ValueError(
                f"neg_radius ({self.neg_radius}) must be at least pos_radius ({self.pos_radius})"
            )
        return self


class TCN(Algorithm):
    """One contiguous window of T frames per video; ``tcn_loss`` within each video.

    ``generator`` feeds the negatives' draws (the trainer checkpoints it)."""

    name = "tcn"
    frame_sampler = "window"
    loss_config = TCNLossConfig
    presets = {
        "paper": {"data": {"frames_per_video": 40}, "train": {"max_iters": 4000}},
        "cpu": {"data": {"frames_per_video": 40}},
    }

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
