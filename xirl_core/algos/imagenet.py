"""ImageNet baseline: the pretrained ResNet-18's 512-d pooled features, never trained.

The paper's frozen-backbone baseline (docs/design/baselines.md, "ImageNet features").
The run is written like any other (config, metadata, one checkpoint of the weights,
validation figures at iteration 0) so embed-goal, eval-alignment, visualize and train-rl
take it as they take a trained run. Random weights would not be this baseline, so a
missing ImageNet checkpoint stops the run before anything is written
(``xirl_core.pretrain.checks``).
"""

from __future__ import annotations

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.errors import RunError


class ImageNet(Algorithm):
    name = "imagenet"
    frame_sampler = "uniform"  # unused: no training batches, and no valid/loss

    def _loss(
        self, embs: torch.Tensor, batch: VideoBatch, features: torch.Tensor | None = None
    ) -> torch.Tensor:
        raise RunError("the imagenet baseline does not train: it has no loss")
