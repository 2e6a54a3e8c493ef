"""ResNet-18 image encoder whose parameter names match torchvision's ``resnet18``.

The backbone (``conv1``, ``bn1``, ``layer1`` .. ``layer4``) uses the same module names
and shapes as torchvision's ImageNet model, so its checkpoint (``resnet18-*.pth`` in the
torch hub cache) loads into it with :func:`load_imagenet_weights`; torchvision itself is
not needed. Instead of the 1000-way ``fc`` the encoder ends in ``head``, a
``Linear(feature_dim, embedding_dim)`` (the reference's "one Linear(512, 32)"), or
none (``embedding_dim=None``: the 512-d pooled features are the embedding, the
ImageNet baseline, docs/design/baselines.md).

Input is float (N, 3, H, W) in [0, 1] with no ImageNet mean/std normalisation, as in
the XIRL reference. Nothing here downloads anything.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import torch
from torch import nn

from xirl_core.errors import XirlError

STANDARD_WIDTH = 64
STANDARD_DEPTH = 4
CHECKPOINT_GLOB = "resnet18-*.pth"


class BasicBlock(nn.Module):
    """Two 3x3 conv + BatchNorm layers with an identity (or 1x1 conv) shortcut."""

    def __init__(self, in_channels: int, out_channels: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(
            in_channels, out_channels, kernel_size=3, stride=stride, padding=1, bias=False
        )
        self.bn1 = nn.BatchNorm2d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(
            out_channels, out_channels, kernel_size=3, stride=1, padding=1, bias=False
        )
        self.bn2 = nn.BatchNorm2d(out_channels)
        self.downsample: nn.Module | None = None
        if stride != 1 or in_channels != out_channels:
            self.downsample = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, kernel_size=1, stride=stride, bias=False),
                nn.BatchNorm2d(out_channels),
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shortcut = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + shortcut)


class ResNet18(nn.Module):
    """ResNet-18 backbone (torchvision names), global average pool, ``head`` Linear.

    ``width`` is the channel count of the stem and of ``layer1`` (64 in the standard
    network) and doubles per stage; ``depth`` (1..4) is how many of the four stages are
    built, so ``feature_dim = width * 2 ** (depth - 1)`` (512 in the standard network).
    Only ``width=64, depth=4`` fits the ImageNet checkpoint. The stages are
    ``layer1`` .. ``layer{depth}``; ``stage_channels`` are their output channels.
    """

    def __init__(self, embedding_dim: int | None = 32, width: int = 64, depth: int = 4) -> None:
        super().__init__()
        if (embedding_dim is not None and embedding_dim < 1) or width < 1 or not 1 <= depth <= 4:
            raise ValueError(
                "embedding_dim and width must be >= 1 and depth in 1..4, got "
                f"{embedding_dim}, {width}, {depth}"
            )
        self.width = width
        self.depth = depth
        self.conv1 = nn.Conv2d(3, width, kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        channels = width
        for stage in range(depth):
            out = width * 2**stage
            stride = 1 if stage == 0 else 2
            blocks = nn.Sequential(BasicBlock(channels, out, stride), BasicBlock(out, out))
            self.add_module(f"layer{stage + 1}", blocks)
            channels = out
        self.feature_dim = channels
        self.stage_channels = tuple(width * 2**stage for stage in range(depth))
        for module in self.modules():
            if isinstance(module, nn.Conv2d):
                nn.init.kaiming_normal_(module.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(module, nn.BatchNorm2d):
                nn.init.ones_(module.weight)
                nn.init.zeros_(module.bias)
        # Created after the loop above so it keeps nn.Linear's default init.
        self.head, self.embedding_dim = make_head(channels, embedding_dim)

    def stages(self) -> list[nn.Module]:
        return [getattr(self, f"layer{i + 1}") for i in range(self.depth)]

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """Pooled backbone features, (N, 3, H, W) -> (N, feature_dim)."""
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        for stage in self.stages():
            x = stage(x)
        return x.mean(dim=(-2, -1))

    def forward_with_features(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(embeddings (N, embedding_dim), pooled features (N, feature_dim))."""
        pooled = self.features(x)
        return self.head(pooled), pooled

    def forward_with_feature_maps(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """(embeddings (N, embedding_dim), each stage's output (N, stage_channels[i],
        H_i, W_i), ``layer1``'s first): the maps a U-Net decoder takes as skips."""
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        maps = []
        for stage in self.stages():
            x = stage(x)
            maps.append(x)
        return self.head(x.mean(dim=(-2, -1))), maps

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


def make_head(feature_dim: int, embedding_dim: int | None) -> tuple[nn.Module, int]:
    """(head, embedding size): ``Linear(feature_dim, embedding_dim)``, or for ``None`` no
    head at all (the identity; the embedding is the features)."""
    if embedding_dim is None:
        return nn.Identity(), feature_dim
    return nn.Linear(feature_dim, embedding_dim), embedding_dim


def imagenet_search_dir() -> Path:
    """Where torchvision caches downloaded weights, and so where we look for them."""
    return Path(torch.hub.get_dir()) / "checkpoints"


def find_imagenet_checkpoint(path: Path | None = None) -> Path | None:
    """The ResNet-18 ImageNet checkpoint to load, or None if the hub cache has none.

    An explicit ``path`` must be an existing file (else :class:`XirlError`). Without one,
    ``<torch hub dir>/checkpoints/resnet18-*.pth`` is searched (first in sorted order).
    Nothing is downloaded.
    """
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise XirlError(f"ResNet-18 checkpoint not found: {path}")
        return path
    found = sorted(p for p in imagenet_search_dir().glob(CHECKPOINT_GLOB) if p.is_file())
    return found[0] if found else None


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    if text.startswith("Weights only load failed"):
        # torch's advice (weights_only=False) is wrong here; name the unpickler's reason.
        reason = text.split("WeightsUnpickler error:", 1)[-1].strip().splitlines()
        cause = reason[0].strip() if reason and "WeightsUnpickler" in text else "unknown"
        return f"not a plain tensor state dict ({cause})"
    return text.splitlines()[0] if text else type(error).__name__


def _read_state_dict(path: Path) -> Mapping[str, torch.Tensor]:
    try:
        loaded = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # corrupt, truncated, not a torch file, unreadable
        raise XirlError(f"cannot read ResNet-18 checkpoint {path}: {_first_line(error)}") from error
    for key in ("state_dict", "model"):
        if isinstance(loaded, Mapping) and isinstance(loaded.get(key), Mapping):
            loaded = loaded[key]
            break
    if not isinstance(loaded, Mapping) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in loaded.items()
    ):
        raise XirlError(
            f"ResNet-18 checkpoint {path} is not a state dict of tensors "
            f"(got {type(loaded).__name__})"
        )
    return loaded


def _shortlist(keys: list[str], limit: int = 3) -> str:
    more = f" (+{len(keys) - limit} more)" if len(keys) > limit else ""
    return ", ".join(keys[:limit]) + more


def load_imagenet_weights(model: ResNet18, path: Path) -> None:
    """Copy a torchvision ResNet-18 checkpoint into ``model``'s backbone, in place.

    Accepts a plain state dict or one nested under ``"state_dict"`` / ``"model"``.
    ``fc.*`` is dropped and ``head`` is left as it is. Every backbone tensor of the
    model must be in the file with the same shape, and the file may hold no other
    backbone tensors, else :class:`XirlError` (one line naming the file and the first
    offending keys). ``num_batches_tracked`` may be absent (old checkpoints lack it).
    """
    path = Path(path)
    loaded = {k: v for k, v in _read_state_dict(path).items() if not k.startswith("fc.")}
    own = {k: v for k, v in model.state_dict().items() if not k.startswith("head.")}
    optional = {k for k in own if k.endswith("num_batches_tracked")}
    missing = [k for k in own if k not in loaded and k not in optional]
    unexpected = [k for k in loaded if k not in own]
    mismatched = [
        f"{k} {tuple(loaded[k].shape)} vs {tuple(v.shape)}"
        for k, v in own.items()
        if k in loaded and loaded[k].shape != v.shape
    ]
    problems = []
    if missing:
        problems.append(f"missing {_shortlist(missing)}")
    if unexpected:
        problems.append(f"unexpected {_shortlist(unexpected)}")
    if mismatched:
        problems.append(f"shape mismatch {_shortlist(mismatched)}")
    if problems:
        raise XirlError(
            f"ResNet-18 checkpoint {path} does not fit this encoder (width {model.width}, "
            f"depth {model.depth}): {'; '.join(problems)}; it fits only width "
            f"{STANDARD_WIDTH}, depth {STANDARD_DEPTH}"
        )
    merged = dict(model.state_dict())
    merged.update(loaded)
    model.load_state_dict(merged, strict=True)
