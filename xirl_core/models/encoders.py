"""Image encoders phi: float frames (N, 3, H, W) in [0, 1] -> embeddings (N, D).

``ENCODERS`` maps a config name to a constructor taking plain keyword arguments
(``xirl_core.encoder_runs.build_encoder`` is the one place that reads the config):
``small_cnn`` (below, trained from scratch) and ``resnet18`` (``xirl_core.models.resnet``,
torchvision parameter names, so an ImageNet checkpoint can be loaded into it).
Every encoder uses BatchNorm: the trainer keeps it in training mode on the B*T frames
of a batch, and embedding for the goal, the reward and evaluation switches it to eval
mode (``xirl_core.models.embedder``).

What the trainer and the algorithms rely on, on every encoder:

- ``feature_dim``: the size of the pooled backbone features (before the head);
- ``embedding_dim``: the size of ``forward``'s output; ``embedding_dim=None`` builds no
  head (``head`` is the identity), so the embedding is the pooled features themselves
  (the ImageNet baseline's 512-d ResNet-18 features);
- ``forward_with_features(x)``: (embeddings, pooled features) of one forward pass, for
  algorithms that train something on the features as well (LIFS's pooled decoder);
- ``stage_channels`` and ``forward_with_feature_maps(x)``: (embeddings, the output map
  of each stage, the first (finest) first) of one forward pass, for a decoder that
  takes every stage's map as a skip connection (LIFS's U-Net).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from xirl_core.config.pretrain import ENCODER_NAMES
from xirl_core.models.resnet import ResNet18, make_head
from xirl_core.registry import Registry


class SmallCNN(nn.Module):
    """``depth`` stride-2 3x3 conv + BatchNorm + ReLU blocks, global average pool, Linear.

    Channels start at ``width`` and double per block up to ``8 * width``. Meant for
    32-128 px inputs trained from scratch on a CPU: at 64 px, ``depth`` 4 leaves a
    4 x 4 map before the pool. The output is a plain linear embedding (no norm), as the
    reference's ResNet-18 head (one Linear(512, 32), docs/design/method.md); with
    ``embedding_dim=None`` there is no head and the pooled features are the output.
    ``features`` is the conv stack (a module, not a method as on the ResNet: the name
    is in the state dicts of existing checkpoints); each block is a stage.
    """

    def __init__(self, embedding_dim: int | None = 32, width: int = 32, depth: int = 4) -> None:
        super().__init__()
        if (embedding_dim is not None and embedding_dim < 1) or width < 1 or depth < 1:
            raise ValueError(
                f"embedding_dim, width and depth must be >= 1, got {embedding_dim}, "
                f"{width}, {depth}"
            )
        layers: list[nn.Module] = []
        channels = 3
        self.depth = depth
        self.stage_channels = tuple(width * 2 ** min(i, 3) for i in range(depth))
        for out in self.stage_channels:
            layers += [
                nn.Conv2d(channels, out, kernel_size=3, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(out),
                nn.ReLU(inplace=True),
            ]
            channels = out
        self.features = nn.Sequential(*layers)
        self.feature_dim = channels
        self.head, self.embedding_dim = make_head(channels, embedding_dim)

    def forward_with_features(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(embeddings (N, embedding_dim), pooled features (N, feature_dim))."""
        pooled = self.features(x).mean(dim=(-2, -1))
        return self.head(pooled), pooled

    def forward_with_feature_maps(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """(embeddings (N, embedding_dim), each block's output (N, stage_channels[i],
        H_i, W_i), the first block's first)."""
        maps = []
        for i in range(self.depth):  # conv, BatchNorm, ReLU per block
            x = self.features[3 * i : 3 * i + 3](x)
            maps.append(x)
        return self.head(x.mean(dim=(-2, -1))), maps

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x).mean(dim=(-2, -1)))


# name -> constructor(embedding_dim=..., width=..., depth=...)
# One per name of the config's ENCODER_NAMES.
ENCODERS: Registry[Callable[..., nn.Module]] = ENCODER_NAMES.implemented_by(
    {"small_cnn": SmallCNN, "resnet18": ResNet18}
)
