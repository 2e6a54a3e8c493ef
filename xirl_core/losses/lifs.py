"""LIFS loss: time-aligned invariance plus an autoencoder's reconstruction.

The LIFS baseline (docs/design/baselines.md, "LIFS"; Gupta et al. 2017, "Learning
Invariant Feature Spaces"). The T frames of each video are evenly strided, so frame t of
every video of a batch is at the same share of its task; embeddings with the same time
index are pulled together across videos:

    invariance = mean over time t and video pairs i < j of ||e_it - e_jt||^2 / temperature

and, so that the embedding cannot satisfy that by collapsing, a decoder reconstructs
each frame (28 x 28) from the encoder's features (the reference's U-Net on its stage maps,
``xirl_core.algos.lifs``; the decoder is the caller's, this takes its output):

    loss = invariance + reconstruction_weight * MSE(reconstruction, target)
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from xirl_core.errors import XirlError


def invariance_loss(embs: torch.Tensor, temperature: float) -> torch.Tensor:
    """Mean over t and pairs i < j of ||embs[i, t] - embs[j, t]||^2 / temperature."""
    if embs.ndim != 3 or embs.shape[0] < 2:
        raise XirlError(f"LIFS needs embeddings (B >= 2, T, D), got {tuple(embs.shape)}")
    i, j = torch.triu_indices(embs.shape[0], embs.shape[0], offset=1, device=embs.device)
    return ((embs[i] - embs[j]) ** 2).sum(-1).mean() / temperature


def lifs_loss(
    embs: torch.Tensor,
    reconstruction: torch.Tensor,
    target: torch.Tensor,
    *,
    temperature: float,
    reconstruction_weight: float,
) -> torch.Tensor:
    """``invariance_loss(embs)`` + weight * MSE of ``reconstruction`` against ``target``
    (any equal shapes, e.g. (B * T, 3, 28, 28)); the settings are ``LIFSLossConfig``'s."""
    if reconstruction.shape != target.shape:
        raise XirlError(
            f"reconstruction {tuple(reconstruction.shape)} and target "
            f"{tuple(target.shape)} differ in shape"
        )
    recon = F.mse_loss(reconstruction, target)
    return invariance_loss(embs, temperature) + reconstruction_weight * recon
