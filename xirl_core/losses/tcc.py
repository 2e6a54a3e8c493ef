"""Deterministic temporal cycle-consistency (TCC) loss, all ordered pairs at once.

Spec: "TCC loss (deterministic, the X-MAGICAL setting)". For embeddings E (B, T, D)
and every ordered pair (i, j), i != j:

    alpha  = softmax_rows(sim(E_i, E_j))     (T, T)  soft nearest neighbours in j
    v      = alpha @ E_j                      (T, D)
    logits = sim(v, E_i)                      (T, T)  row t should point back at t

sim "l2" is -(squared euclidean distance) / D / temperature (/ D only when the
embeddings are not unit-normalised), "cosine" is dot / temperature (a cosine when
``normalize_embeddings``). The B(B-1) pairs are stacked on a leading axis, so one call
is a handful of batched matmuls, with no Python loop over pairs. Normalised time is
steps = frame index / the video's frame count.

Loss types (``LOSS_TYPES``), averaged over all B(B-1)T rows:

- regression_mse: mu = softmax(logits) @ steps, (mu - steps[t])^2 (the default);
- regression_mse_var: exp(-log var) (mu - steps[t])^2 + lambda log var,
  var = softmax(logits) @ (steps - mu)^2 (lambda 0.001; var clamped at 1e-12 so a
  collapsed row cannot give log 0);
- regression_huber: Huber(mu, steps[t]) with delta 0.1;
- classification: cross-entropy of logits against label t, label smoothing 0.1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from xirl_core.errors import XirlError


@dataclass(frozen=True)
class TCCOptions:
    """The loss's settings, plain values (spec: X-MAGICAL values as defaults)."""

    loss_type: str = "regression_mse"
    similarity: str = "l2"
    temperature: float = 1.0
    normalize_embeddings: bool = False
    variance_lambda: float = 0.001
    huber_delta: float = 0.1
    label_smoothing: float = 0.1


def neg_squared_l2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """-||a_s - b_t||^2 for (..., S, D), (..., T, D) -> (..., S, T).

    The expanded form (no sqrt), so identical rows have a finite gradient, unlike
    torch.cdist."""
    a2 = (a * a).sum(-1, keepdim=True)
    b2 = (b * b).sum(-1).unsqueeze(-2)
    return -(a2 + b2 - 2.0 * a @ b.transpose(-1, -2))


def dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return a @ b.transpose(-1, -2)


# name -> (similarity function, whether it is divided by D when not unit-normalised)
SIMILARITIES: dict[str, tuple[Callable[[torch.Tensor, torch.Tensor], torch.Tensor], bool]] = {
    "l2": (neg_squared_l2, True),
    "cosine": (dot, False),
}


def _predicted_time(logits: torch.Tensor, steps: torch.Tensor) -> tuple[torch.Tensor, ...]:
    beta = logits.softmax(dim=-1)
    mu = (beta * steps.unsqueeze(-2)).sum(-1)
    return beta, mu


def regression_mse(logits: torch.Tensor, steps: torch.Tensor, opts: TCCOptions) -> torch.Tensor:
    _, mu = _predicted_time(logits, steps)
    return F.mse_loss(mu, steps)


def regression_mse_var(logits: torch.Tensor, steps: torch.Tensor, opts: TCCOptions) -> torch.Tensor:
    beta, mu = _predicted_time(logits, steps)
    var = (beta * (steps.unsqueeze(-2) - mu.unsqueeze(-1)) ** 2).sum(-1)
    log_var = var.clamp_min(1e-12).log()
    return (torch.exp(-log_var) * (steps - mu) ** 2 + opts.variance_lambda * log_var).mean()


def regression_huber(logits: torch.Tensor, steps: torch.Tensor, opts: TCCOptions) -> torch.Tensor:
    _, mu = _predicted_time(logits, steps)
    return F.huber_loss(mu, steps, delta=opts.huber_delta)


def classification(logits: torch.Tensor, steps: torch.Tensor, opts: TCCOptions) -> torch.Tensor:
    t = logits.shape[-1]
    labels = torch.arange(t, device=logits.device).expand(logits.shape[:-1])
    return F.cross_entropy(
        logits.reshape(-1, t), labels.reshape(-1), label_smoothing=opts.label_smoothing
    )


# name -> loss(logits (P, T, T), steps of video i (P, T), options) -> scalar
LOSS_TYPES: dict[str, Callable[[torch.Tensor, torch.Tensor, TCCOptions], torch.Tensor]] = {
    "regression_mse": regression_mse,
    "regression_mse_var": regression_mse_var,
    "regression_huber": regression_huber,
    "classification": classification,
}


def tcc_loss(
    embs: torch.Tensor,
    frame_idxs: torch.Tensor,
    num_frames: torch.Tensor,
    opts: TCCOptions = TCCOptions(),  # noqa: B008 (frozen, so a shared default is safe)
) -> torch.Tensor:
    """Mean TCC loss of embeddings (B, T, D) of frames ``frame_idxs`` (B, T) of videos
    with ``num_frames`` (B,) frames each."""
    if embs.ndim != 3 or embs.shape[0] < 2:
        raise XirlError(f"TCC needs embeddings (B >= 2, T, D), got {tuple(embs.shape)}")
    if tuple(frame_idxs.shape) != tuple(embs.shape[:2]) or num_frames.shape != embs.shape[:1]:
        raise XirlError(
            f"frame_idxs {tuple(frame_idxs.shape)} and num_frames {tuple(num_frames.shape)} "
            f"must be (B, T) = {tuple(embs.shape[:2])} and (B,)"
        )
    if opts.similarity not in SIMILARITIES or opts.loss_type not in LOSS_TYPES:
        raise XirlError(
            f"unknown TCC similarity {opts.similarity!r} or loss type {opts.loss_type!r}; "
            f"known: {', '.join(SIMILARITIES)} and {', '.join(LOSS_TYPES)}"
        )
    b, _, d = embs.shape
    if opts.normalize_embeddings:
        embs = F.normalize(embs, dim=-1)
    sim, per_dim = SIMILARITIES[opts.similarity]
    scale = opts.temperature * (d if per_dim and not opts.normalize_embeddings else 1)
    steps = frame_idxs.to(embs.dtype) / num_frames.to(embs.dtype).unsqueeze(-1)
    i, j = torch.nonzero(~torch.eye(b, dtype=torch.bool, device=embs.device), as_tuple=True)
    emb_i, emb_j = embs[i], embs[j]  # (P, T, D), P = B(B-1) ordered pairs
    alpha = (sim(emb_i, emb_j) / scale).softmax(dim=-1)
    nearest = alpha @ emb_j
    logits = sim(nearest, emb_i) / scale
    return LOSS_TYPES[opts.loss_type](logits, steps[i], opts)
