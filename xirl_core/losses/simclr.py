"""SimCLR's NT-Xent loss: two views of each frame are each other's only positive.

For N frames seen twice (views a and b, two independent augmentations), z = the 2N
unit-normalised embeddings and s = z z^T / temperature; row k's positive is the other
view of its frame and its negatives the other 2N - 2 embeddings:

    loss = mean over the 2N rows of -log(exp(s[k, pos]) / sum over l != k of exp(s[k, l]))

(Chen et al. 2020, "A Simple Framework for Contrastive Learning of Visual
Representations".)
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from xirl_core.errors import XirlError


def nt_xent_loss(a: torch.Tensor, b: torch.Tensor, temperature: float) -> torch.Tensor:
    """NT-Xent of two views (N, D) and (N, D), row k of each the same frame (the
    temperature is ``SimCLRLossConfig``'s, validated there)."""
    if a.ndim != 2 or a.shape != b.shape or a.shape[0] < 1:
        raise XirlError(
            f"NT-Xent needs two views (N, D) of equal shape, got {tuple(a.shape)} and "
            f"{tuple(b.shape)}"
        )
    n = a.shape[0]
    z = F.normalize(torch.cat([a, b]), dim=-1)
    sim = z @ z.T / temperature
    sim = sim.masked_fill(torch.eye(2 * n, dtype=torch.bool, device=z.device), float("-inf"))
    labels = torch.cat([torch.arange(n, 2 * n), torch.arange(n)]).to(z.device)
    return F.cross_entropy(sim, labels)
