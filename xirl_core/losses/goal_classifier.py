"""Goal classifier loss: binary cross-entropy of goal frames against earlier frames.

The goal-classifier baseline (docs/design/baselines.md, "Goal classifier"). Each video's
frames come from the "goal" sampler: index 0 is a goal frame (one of the video's last
5), the other T - 1 are earlier frames. The model's one output is a logit; the loss is
the mean BCE over all B*T frames with label 1 at index 0 and 0 elsewhere. Its reward is
sigmoid(logit).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from xirl_core.errors import XirlError


def goal_labels(b: int, t: int, device: torch.device | str | None = None) -> torch.Tensor:
    """float (B, T): 1 at each video's index 0 (its goal frame), 0 elsewhere."""
    labels = torch.zeros((b, t), device=device)
    labels[:, 0] = 1.0
    return labels


def goal_classifier_loss(logits: torch.Tensor) -> torch.Tensor:
    """Mean BCE of logits (B, T) or (B, T, 1) of "goal"-sampled frames."""
    if logits.ndim == 3 and logits.shape[-1] == 1:
        logits = logits.squeeze(-1)
    if logits.ndim != 2:
        raise XirlError(
            f"the goal classifier needs one logit per frame, (B, T) or (B, T, 1), got "
            f"{tuple(logits.shape)}"
        )
    return F.binary_cross_entropy_with_logits(
        logits, goal_labels(*logits.shape, device=logits.device)
    )
