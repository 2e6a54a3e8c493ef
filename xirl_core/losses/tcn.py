"""Time-contrastive (TCN) loss, single view: nearby frames together, distant ones apart.

The reference's TCN baseline (docs/design/baselines.md, "TCN"). Within each video of the
batch, every frame is an anchor; its positives are the frames at most ``pos_radius``
frames away (index distance, so +-1: two positives, one at either end of a window), its
negatives ``num_negatives`` frames drawn uniformly, with replacement, from those more
than ``neg_radius`` frames away. With d = ||e_a - e_x||^2 / temperature (unit-normalised
embeddings by default):

    loss(anchor) = sum over positives of d  +  sum over negatives of max(0, margin - d)^2

averaged over all anchors of all videos. An anchor with no frame far enough away (a
short video) has no negative term. The negatives are drawn from ``generator`` on its
own device (CPU for ``None``: torch's global generator), so a seeded run draws the same
ones whatever device the embeddings are on.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from xirl_core.errors import XirlError


def squared_distances(embs: torch.Tensor) -> torch.Tensor:
    """(B, T, D) -> (B, T, T) squared euclidean distances within each video (the
    expanded form: finite gradients on identical rows, unlike torch.cdist)."""
    sq = (embs * embs).sum(-1)
    return (sq.unsqueeze(-1) + sq.unsqueeze(-2) - 2.0 * embs @ embs.transpose(-1, -2)).clamp_min(
        0.0
    )


def draw_negatives(
    frame_idxs: torch.Tensor,
    neg_radius: int,
    num_negatives: int,
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(negatives (B, T, K) positions within each video, has_negative (B, T) bool).

    An anchor without any candidate gets its own position K times (and False)."""
    where = generator.device if generator is not None else torch.device("cpu")
    idx = frame_idxs.to(where)
    far = (idx.unsqueeze(-1) - idx.unsqueeze(-2)).abs() > neg_radius  # (B, T, T)
    has = far.any(-1)
    weights = far.float()
    b, t = idx.shape
    eye = torch.eye(t, device=where).expand(b, t, t)
    weights = torch.where(has.unsqueeze(-1), weights, eye)
    drawn = torch.multinomial(
        weights.reshape(b * t, t), num_negatives, replacement=True, generator=generator
    )
    return drawn.view(b, t, num_negatives).to(frame_idxs.device), has.to(frame_idxs.device)


def tcn_loss(
    embs: torch.Tensor,
    frame_idxs: torch.Tensor,
    *,
    pos_radius: int,
    neg_radius: int,
    num_negatives: int,
    temperature: float,
    margin: float,
    normalize_embeddings: bool,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Mean TCN loss of embeddings (B, T, D) of frames ``frame_idxs`` (B, T). The
    settings are ``TCNLossConfig``'s fields, validated (and defaulted) there."""
    if embs.ndim != 3 or tuple(frame_idxs.shape) != tuple(embs.shape[:2]):
        raise XirlError(
            f"TCN needs embeddings (B, T, D) and frame_idxs (B, T), got "
            f"{tuple(embs.shape)} and {tuple(frame_idxs.shape)}"
        )
    if normalize_embeddings:
        embs = F.normalize(embs, dim=-1)
    dist = squared_distances(embs) / temperature  # (B, T, T)
    gap = (frame_idxs.unsqueeze(-1) - frame_idxs.unsqueeze(-2)).abs()
    positive = (gap >= 1) & (gap <= pos_radius)
    pos_term = (dist * positive).sum(-1)  # (B, T)
    negatives, has = draw_negatives(frame_idxs, neg_radius, num_negatives, generator)
    d_neg = dist.gather(-1, negatives)  # (B, T, K)
    neg_term = (F.relu(margin - d_neg) ** 2).sum(-1) * has
    return (pos_term + neg_term).mean()
