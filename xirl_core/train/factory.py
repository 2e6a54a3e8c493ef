"""The one place that turns a PretrainConfig into the plain arguments of library objects.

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
from xirl_core.losses.tcc import TCCOptions
from xirl_core.models.encoders import ENCODERS


def build_encoder(model: ModelConfig) -> nn.Module:
    return ENCODERS[model.encoder](
        embedding_dim=model.embedding_dim, width=model.width, depth=model.depth
    )


def build_algorithm(config: PretrainConfig) -> Algorithm:
    return ALGORITHMS[config.algo](options=TCCOptions(**config.loss.to_dict()))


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
