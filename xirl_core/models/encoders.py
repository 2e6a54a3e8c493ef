"""Image encoders phi: float frames (N, 3, H, W) in [0, 1] -> embeddings (N, D).

``ENCODERS`` maps a config name to a constructor taking plain keyword arguments
(``xirl_core.train.factory.build_encoder`` is the one place that reads the config):
``small_cnn`` (below, trained from scratch) and ``resnet18`` (``xirl_core.models.resnet``,
torchvision parameter names, so an ImageNet checkpoint can be loaded into it).
Every encoder has an ``embedding_dim`` attribute and uses BatchNorm: the trainer keeps
it in training mode on the B*T frames of a batch, and embedding for the goal, the
reward and evaluation switches it to eval mode (``xirl_core.models.embedder``).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from xirl_core.models.resnet import ResNet18


class SmallCNN(nn.Module):
    """``depth`` stride-2 3x3 conv + BatchNorm + ReLU blocks, global average pool, Linear.

    Channels start at ``width`` and double per block up to ``8 * width``. Meant for
    32-128 px inputs trained from scratch on a CPU: at 64 px, ``depth`` 4 leaves a
    4 x 4 map before the pool. The output is a plain linear embedding (no norm), as the
    reference's ResNet-18 head (spec: Encoder, "one Linear(512, 32)").
    """

    def __init__(self, embedding_dim: int = 32, width: int = 32, depth: int = 4) -> None:
        super().__init__()
        if embedding_dim < 1 or width < 1 or depth < 1:
            raise ValueError(
                f"embedding_dim, width and depth must be >= 1, got {embedding_dim}, "
                f"{width}, {depth}"
            )
        self.embedding_dim = embedding_dim
        layers: list[nn.Module] = []
        channels = 3
        for i in range(depth):
            out = width * 2 ** min(i, 3)
            layers += [
                nn.Conv2d(channels, out, kernel_size=3, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(out),
                nn.ReLU(inplace=True),
            ]
            channels = out
        self.features = nn.Sequential(*layers)
        self.head = nn.Linear(channels, embedding_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x).mean(dim=(-2, -1)))


# name -> constructor(embedding_dim=..., width=..., depth=...)
ENCODERS: dict[str, Callable[..., nn.Module]] = {
    "small_cnn": SmallCNN,
    "resnet18": ResNet18,
}
