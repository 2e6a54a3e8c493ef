"""LIFS baseline: time-aligned invariance plus an autoencoder (spec: Baselines, LIFS).

The frames of each video are evenly strided, so index t of every video is at the same
share of its task; ``lifs_loss`` pulls those embeddings together across videos and
adds the reconstruction error of a decoder (``FeatureDecoder``, owned by the algorithm
and trained with the encoder) that rebuilds each augmented frame at 28 x 28 from the
encoder's pooled features. Without the reconstruction term the embedding can satisfy
the invariance by collapsing; the presets also stop early on valid/loss and keep the
best weights (``train.early_stopping_patience``), as the spec notes LIFS needs.

Difference from the reference: its decoder is a U-Net on the ResNet's feature maps
(skip connections from every stage); ours decodes from the pooled features alone, the
same vector the embedding head sees, so it works with any encoder.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from pydantic import Field
from torch import nn

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.config.pretrain import LossConfig
from xirl_core.losses.lifs import lifs_loss


class LIFSLossConfig(LossConfig):
    """Invariance temperature, reconstruction weight and size (spec values)."""

    temperature: float = Field(
        0.1, gt=0.0, description="Invariance: squared L2 distance / temperature (spec: 0.1)."
    )
    reconstruction_weight: float = Field(
        1.0, ge=0.0, description="Weight of the reconstruction MSE (spec: 1)."
    )
    reconstruction_size: int = Field(
        28, ge=4, le=256, description="Side of the reconstructed frame, pixels (spec: 28)."
    )
    decoder_width: int = Field(
        32, ge=1, le=512, description="Channels of the decoder's last upsampling stage."
    )


class FeatureDecoder(nn.Module):
    """Pooled features (N, F) -> frames (N, 3, size, size) in [0, 1]: a linear map to a
    (4 * width) x (size / 4)^2 grid, two stride-2 transposed convs, a 3x3 conv, sigmoid.
    Sizes that are not a multiple of 4 are resized (bilinear) at the end."""

    def __init__(self, feature_dim: int, size: int = 28, width: int = 32) -> None:
        super().__init__()
        self.size = size
        self.grid = max(1, size // 4)
        self.width = width
        self.project = nn.Linear(feature_dim, 4 * width * self.grid**2)
        self.up = nn.Sequential(
            nn.ReLU(),
            nn.ConvTranspose2d(4 * width, 2 * width, kernel_size=4, stride=2, padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(2 * width, width, kernel_size=4, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(width, 3, kernel_size=3, padding=1),
            nn.Sigmoid(),
        )

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        x = self.project(features).view(-1, 4 * self.width, self.grid, self.grid)
        out = self.up(x)
        if out.shape[-1] != self.size:
            out = F.interpolate(out, size=(self.size, self.size), mode="bilinear")
        return out


class LIFS(Algorithm):
    name = "lifs"
    frame_sampler = "strided"
    loss_config = LIFSLossConfig
    uses_features = True
    # Early stopping: 4 evaluations without a new best valid/loss (cpu: 1000 iterations,
    # paper: 2000), our choice; the spec says only that it matters.
    presets = {
        "paper": {
            "data": {"frames_per_video": 15},
            "train": {"max_iters": 8000, "early_stopping_patience": 4},
        },
        "cpu": {"data": {"frames_per_video": 15}, "train": {"early_stopping_patience": 4}},
    }

    def __init__(
        self,
        temperature: float = 0.1,
        reconstruction_weight: float = 1.0,
        reconstruction_size: int = 28,
        decoder_width: int = 32,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(generator)
        self.temperature = temperature
        self.reconstruction_weight = reconstruction_weight
        self.reconstruction_size = reconstruction_size
        self.decoder_width = decoder_width

    def setup(self, feature_dim: int) -> None:
        self.modules["decoder"] = FeatureDecoder(
            feature_dim, self.reconstruction_size, self.decoder_width
        )

    def _loss(
        self, embs: torch.Tensor, batch: VideoBatch, features: torch.Tensor | None = None
    ) -> torch.Tensor:
        if features is None or "decoder" not in self.modules:
            raise RuntimeError("LIFS needs the encoder's features and its decoder (setup)")
        size = self.reconstruction_size
        target = F.adaptive_avg_pool2d(batch.frames.flatten(0, 1), size)
        reconstruction = self.modules["decoder"](features.flatten(0, 1))
        return lifs_loss(
            embs,
            reconstruction,
            target,
            temperature=self.temperature,
            reconstruction_weight=self.reconstruction_weight,
        )
