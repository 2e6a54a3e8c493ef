"""Distance kinds between embeddings and the goal embedding (docs/design/method.md, step 4).

"l2" is the reference code's plain euclidean distance (the default); "squared" is the
paper text's form. Both are multiplied by the same ``distance_scale`` = 1 / (mean L2
distance of the training videos' first frames to the goal): the paper divides by its
kappa, the mean distance.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from xirl_core.config.fields import DISTANCE_NAMES
from xirl_core.errors import RewardError
from xirl_core.registry import Registry


def l2(embs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    return (embs - goal).norm(dim=-1)


def squared(embs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    return ((embs - goal) ** 2).sum(dim=-1)


# name -> distance(embeddings (N, D), goal (D,)) -> (N,)
DISTANCES: Registry[Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = (
    DISTANCE_NAMES.implemented_by({"l2": l2, "squared": squared}, error=RewardError)
)
