"""Goal classifier baseline: is this frame a goal frame? (docs/design/baselines.md).

The same backbone with a ``Linear(feature_dim, 1)`` head (``model.embedding_dim: 1``,
required), trained with BCE on "goal"-sampled frames. Its reward is the goal
probability sigmoid(logit) of the next frame (reward kind ``goal_probability``), not a
distance to a goal embedding.
"""

from __future__ import annotations

import torch

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.losses.goal_classifier import goal_classifier_loss


class GoalClassifier(Algorithm):
    name = "goal-classifier"
    frame_sampler = "goal"
    reward_kind = "goal_probability"

    def _loss(
        self, embs: torch.Tensor, batch: VideoBatch, features: torch.Tensor | None = None
    ) -> torch.Tensor:
        return goal_classifier_loss(embs)
