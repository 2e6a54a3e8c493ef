"""The one place that turns a PretrainConfig into the plain arguments of library objects
(but the encoder's: ``xirl_core.encoder_runs.build_encoder``, which loading a run needs
too).

Library classes (encoders, algorithms, augment ops, samplers) take plain values, never
config objects, so they can be used and tested on their own.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import nn

from xirl_core.algos import ALGORITHMS, Algorithm
from xirl_core.config.augment import AugmentConfig
from xirl_core.config.pretrain import ModelConfig, OptimConfig, PretrainConfig
from xirl_core.data.augment import (
    ColorJitter,
    GaussianBlur,
    RandomGray,
    RandomResizedCrop,
    VideoAugment,
)
from xirl_core.models.resnet import (
    find_imagenet_checkpoint,
    imagenet_search_dir,
    load_imagenet_weights,
)


def missing_imagenet_checkpoint() -> str:
    """Where an absent ImageNet checkpoint belongs (nothing is ever downloaded)."""
    return (
        "no ImageNet checkpoint: put torchvision's resnet18-*.pth in "
        f"{imagenet_search_dir()} or pass --set model.weights=PATH"
    )


def initialise_encoder(encoder: nn.Module, model: ModelConfig) -> str:
    """Load the weights ``model.init`` asks for; returns what the encoder started from.

    ImageNet weights come only from a local file (``model.weights`` or the torch hub
    cache): with none there, training starts from random weights and the returned text
    says so, for the run's log and metadata.
    """
    if model.init == "random":
        return "random"
    path = find_imagenet_checkpoint(model.weights)
    if path is None:
        return f"random ({missing_imagenet_checkpoint()})"
    load_imagenet_weights(encoder, path)  # type: ignore[arg-type]
    return f"imagenet ({path})"


def init_weights_note(encoder: str, init_weights: str) -> str:
    """The line telling the user what ``encoder`` started from, "weights" after the kind
    of ``initialise_encoder``'s text (kept as it is in metadata.json): "encoder
    resnet18: random weights (no ImageNet checkpoint: ...)"."""
    kind, _, detail = init_weights.partition(" ")
    return f"encoder {encoder}: {kind} weights {detail}".rstrip()


def build_algorithm(config: PretrainConfig, generator: torch.Generator | None = None) -> Algorithm:
    """``generator`` feeds a stochastic loss's draws (the trainer checkpoints it). The
    algorithm's own modules (``Algorithm.setup``) are the caller's to build."""
    return ALGORITHMS[config.algo](**config.loss.model_dump(), generator=generator)


def build_augment(augment: AugmentConfig) -> VideoAugment:
    """The ops in the reference's order: crop, colour jitter, gray, blur."""
    if not augment.enabled:
        return VideoAugment([])
    crop, jitter, blur = augment.crop, augment.color_jitter, augment.blur
    return VideoAugment(
        [
            RandomResizedCrop(scale=crop.scale, ratio=crop.ratio, p=crop.p),
            ColorJitter(
                brightness=jitter.brightness,
                contrast=jitter.contrast,
                saturation=jitter.saturation,
                hue=jitter.hue,
                p=jitter.p,
            ),
            RandomGray(p=augment.gray.p),
            GaussianBlur(kernel_at_reference=blur.kernel_at_112, sigma=blur.sigma, p=blur.p),
        ]
    )


def build_optimizer(params: Iterable[nn.Parameter], optim: OptimConfig) -> torch.optim.Optimizer:
    return torch.optim.Adam(params, lr=optim.lr, betas=optim.betas, weight_decay=optim.weight_decay)
