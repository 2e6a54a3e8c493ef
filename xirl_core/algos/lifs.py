"""LIFS baseline: time-aligned invariance plus an autoencoder (docs/design/baselines.md).

The frames of each video are evenly strided, so index t of every video is at the same
share of its task; ``lifs_loss`` pulls those embeddings together across videos and
adds the reconstruction error of a decoder (owned by the algorithm and trained with
the encoder) that rebuilds each augmented frame at 28 x 28. Without the
reconstruction term the embedding can satisfy the invariance by collapsing; the
presets also stop early on valid/loss and keep the best weights
(``train.early_stopping_patience``), which LIFS needs (docs/design/baselines.md, "LIFS").

The decoder is the reference's U-Net (``loss.decoder: unet``, both presets): it starts from
the encoder's last stage map and takes every earlier stage's map as a skip connection
(``forward_with_feature_maps``, any encoder of ``xirl_core.models.encoders``), so the
reconstruction's gradient reaches the early stages directly. ``pooled``
(``FeatureDecoder``) decodes from the pooled features alone: the decoder of run folders
written before the U-Net, whose config.yaml has no ``decoder`` key and so loads as
``pooled`` (the field's default; ``ADDED_OFF_VALUES`` keeps their fingerprint).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.lifs import lifs_loss
from xirl_core.registry import Registry


class FeatureDecoder(nn.Module):
    """Pooled features (N, F) -> frames (N, 3, size, size) in [0, 1]: a linear map to a
    (4 * width) x (size / 4)^2 grid, two stride-2 transposed convs, a 3x3 conv, sigmoid.
    Sizes that are not a multiple of 4 are resized (bilinear) at the end."""

    takes_feature_maps = False

    @classmethod
    def for_encoder(cls, encoder: nn.Module, size: int, width: int) -> FeatureDecoder:
        return cls(int(encoder.feature_dim), size, width)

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


def _upsample(x: torch.Tensor, size: Sequence[int]) -> torch.Tensor:
    """Bilinear resize of the last two axes to ``size`` (nothing to do at that size)."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x, size=tuple(size), mode="bilinear", align_corners=False)


class UNetDecoder(nn.Module):
    """The encoder's stage maps -> frames (N, 3, size, size) in [0, 1], a U-Net.

    It starts from the last (coarsest) stage's map. For each earlier stage, coarsest
    first, it upsamples (bilinear) to that stage's map, concatenates the map (the skip
    connection) and applies two 3x3 conv + ReLU with that stage's channel count
    (``blocks[i]`` is stage i's). Then it resizes to ``size`` x ``size`` (28 in the
    reference, whatever the input size), one 3x3 conv + ReLU to ``width`` channels and a
    3x3 conv to RGB, sigmoid. No BatchNorm: it computes the same in training and
    validation. Each map may be of any spatial size (odd ones included)."""

    takes_feature_maps = True

    @classmethod
    def for_encoder(cls, encoder: nn.Module, size: int, width: int) -> UNetDecoder:
        return cls(tuple(encoder.stage_channels), size, width)

    def __init__(self, stage_channels: Sequence[int], size: int = 28, width: int = 32) -> None:
        super().__init__()
        channels = [int(c) for c in stage_channels]
        if not channels or min(channels) < 1 or size < 1 or width < 1:
            raise ValueError(
                f"stage channels (at least one), size and width must be >= 1, got "
                f"{channels}, {size}, {width}"
            )
        self.size = size
        self.stage_channels = tuple(channels)
        self.blocks = nn.ModuleList(
            nn.Sequential(
                nn.Conv2d(channels[i + 1] + channels[i], channels[i], kernel_size=3, padding=1),
                nn.ReLU(inplace=True),
                nn.Conv2d(channels[i], channels[i], kernel_size=3, padding=1),
                nn.ReLU(inplace=True),
            )
            for i in range(len(channels) - 1)
        )
        self.head = nn.Sequential(
            nn.Conv2d(channels[0], width, kernel_size=3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(width, 3, kernel_size=3, padding=1),
            nn.Sigmoid(),
        )

    def forward(self, maps: Sequence[torch.Tensor]) -> torch.Tensor:
        """``maps``: one (N, stage_channels[i], H_i, W_i) per stage, the first stage first."""
        if len(maps) != len(self.stage_channels):
            raise ValueError(f"expected {len(self.stage_channels)} stage maps, got {len(maps)}")
        x = maps[-1]
        for i in reversed(range(len(self.blocks))):
            skip = maps[i]
            x = self.blocks[i](torch.cat([_upsample(x, skip.shape[-2:]), skip], dim=1))
        return self.head(_upsample(x, (self.size, self.size)))


# loss.decoder -> the decoder module (built for an encoder by ``for_encoder``)
DECODERS: Registry[type[FeatureDecoder] | type[UNetDecoder]] = Registry(
    "LIFS decoder", {"unet": UNetDecoder, "pooled": FeatureDecoder}
)


class LIFS(Algorithm):
    name = "lifs"
    frame_sampler = "strided"
    uses_features = True

    def __init__(
        self,
        *,
        temperature: float,
        reconstruction_weight: float,
        reconstruction_size: int,
        decoder_width: int,
        decoder: str,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(generator=generator)
        self.temperature = temperature
        self.reconstruction_weight = reconstruction_weight
        self.reconstruction_size = reconstruction_size
        self.decoder_width = decoder_width
        self.decoder_type = DECODERS.get(decoder)
        self.feature_maps = self.decoder_type.takes_feature_maps

    def setup(self, encoder: nn.Module) -> None:
        self.modules["decoder"] = self.decoder_type.for_encoder(
            encoder, self.reconstruction_size, self.decoder_width
        )

    def _loss(
        self,
        embs: torch.Tensor,
        batch: VideoBatch,
        features: torch.Tensor | Sequence[torch.Tensor] | None = None,
    ) -> torch.Tensor:
        if features is None or "decoder" not in self.modules:
            raise RuntimeError("LIFS needs the encoder's features and its decoder (setup)")
        size = self.reconstruction_size
        target = F.adaptive_avg_pool2d(batch.frames.flatten(0, 1), size)
        # stage maps are already (B * T, C, H, W); pooled features are (B, T, F)
        decoder_input = features if self.feature_maps else features.flatten(0, 1)
        # The U-Net runs in its maps' precision (bf16 from a bf16 encoder); the loss in fp32.
        maps_bf16 = self.feature_maps and features[0].dtype == torch.bfloat16
        device = batch.frames.device.type
        with torch.autocast(device, dtype=torch.bfloat16, enabled=maps_bf16):
            reconstruction = self.modules["decoder"](decoder_input).float()
        return lifs_loss(
            embs,
            reconstruction,
            target,
            temperature=self.temperature,
            reconstruction_weight=self.reconstruction_weight,
        )
