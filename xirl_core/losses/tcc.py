"""Temporal cycle-consistency (TCC) loss: deterministic (all pairs) or stochastic cycles.

The loss as XIRL defines it (docs/design/method.md, "The TCC loss"). For embeddings E
(B, T, D), a cycle starts at frame t of video i, jumps to its soft nearest neighbour in
another video j and comes back to i:

    alpha  = softmax(sim(E_i[t], E_j))     (T,)  soft nearest neighbour in j
    v      = alpha @ E_j                   (D,)
    logits = sim(v, E_i)                   (T,)  should point back at t

sim "l2" is -(squared euclidean distance) / D / temperature (/ D only when the
embeddings are not unit-normalised, so the scale does not grow with D), "cosine" is
dot / temperature (a cosine when ``normalize_embeddings``).

Which cycles are scored:

- deterministic (``stochastic_matching=False``, the X-MAGICAL setting): every frame t
  of every ordered pair (i, j), i != j, i.e. B(B-1)T cycles. The pairs are stacked on
  a leading axis, so one call is a handful of batched matmuls, no Python loop;
- stochastic (``stochastic_matching=True``): ``num_cycles`` (default B*T) random
  cycles, each a video i, a different video j and a start frame t drawn uniformly.
  This is the reference's cheaper estimate: its cost grows with the number of cycles,
  not with B^2. The draws (``draw_cycles``, order documented there) use ``generator``
  so a seeded run is reproducible, and are gathered into batched tensors too.

Time: steps = frame index / the video's frame count (``normalize_indices``, so videos
of different lengths share a [0, 1) clock) or the raw frame indices.

Loss types (``LOSS_TYPES``), averaged over the scored cycles; beta = softmax(logits),
mu = beta @ steps_i, the predicted time of the cycle's return:

- regression_mse: (mu - steps_i[t])^2 (the default);
- regression_mse_var: exp(-log var) (mu - steps_i[t])^2 + lambda log var,
  var = beta @ (steps_i - mu)^2 (lambda 0.001; var clamped at 1e-12 so a collapsed
  row cannot give log 0);
- regression_huber: Huber(mu, steps_i[t]) with delta 0.1;
- classification: cross-entropy of logits against label t, label smoothing 0.1.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F

from xirl_core.config.losses import TCC_LOSS_TYPES, TCC_SIMILARITIES
from xirl_core.errors import XirlError
from xirl_core.registry import Registry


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
# (one per name of the config's TCC_SIMILARITIES)
SIMILARITIES: Registry[tuple[Callable[[torch.Tensor, torch.Tensor], torch.Tensor], bool]] = (
    TCC_SIMILARITIES.implemented_by({"l2": (neg_squared_l2, True), "cosine": (dot, False)})
)


def _predicted_time(
    logits: torch.Tensor, steps: torch.Tensor, labels: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """beta (N, T), mu (N,) and the target time steps[label] (N,) of N cycles."""
    beta = logits.softmax(dim=-1)
    mu = (beta * steps).sum(-1)
    target = steps.gather(-1, labels.unsqueeze(-1)).squeeze(-1)
    return beta, mu, target


def regression_mse(
    logits: torch.Tensor, steps: torch.Tensor, labels: torch.Tensor, **_: float
) -> torch.Tensor:
    _, mu, target = _predicted_time(logits, steps, labels)
    return F.mse_loss(mu, target)


def regression_mse_var(
    logits: torch.Tensor,
    steps: torch.Tensor,
    labels: torch.Tensor,
    *,
    variance_lambda: float,
    **_: float,
) -> torch.Tensor:
    beta, mu, target = _predicted_time(logits, steps, labels)
    var = (beta * (steps - mu.unsqueeze(-1)) ** 2).sum(-1)
    log_var = var.clamp_min(1e-12).log()
    return (torch.exp(-log_var) * (target - mu) ** 2 + variance_lambda * log_var).mean()


def regression_huber(
    logits: torch.Tensor,
    steps: torch.Tensor,
    labels: torch.Tensor,
    *,
    huber_delta: float,
    **_: float,
) -> torch.Tensor:
    _, mu, target = _predicted_time(logits, steps, labels)
    return F.huber_loss(mu, target, delta=huber_delta)


def classification(
    logits: torch.Tensor,
    steps: torch.Tensor,
    labels: torch.Tensor,
    *,
    label_smoothing: float,
    **_: float,
) -> torch.Tensor:
    return F.cross_entropy(logits, labels, label_smoothing=label_smoothing)


# name -> loss(logits (N, T), steps of each cycle's video i (N, T), start frames (N,),
# *, variance_lambda, huber_delta, label_smoothing: each takes the weights it uses) ->
# scalar mean over the N cycles. Both matching modes flatten their cycles to
# this one layout, so a loss type is written once. (One per name of TCC_LOSS_TYPES.)
LOSS_TYPES: Registry[Callable[..., torch.Tensor]] = TCC_LOSS_TYPES.implemented_by(
    {
        "regression_mse": regression_mse,
        "regression_mse_var": regression_mse_var,
        "regression_huber": regression_huber,
        "classification": classification,
    }
)


def draw_cycles(
    b: int,
    t: int,
    num_cycles: int,
    generator: torch.Generator | None = None,
    device: torch.device | str | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(i, j, start), each int64 (num_cycles,): random cycles of length 2, i != j.

    Drawn on the generator's device (CPU for ``None``: torch's global generator) and
    then moved to ``device``, so a CPU generator gives the same cycles whatever device
    the embeddings are on. The draw order is part of the contract (tests replay it):

        i      = randint(0, b, (n,))
        j      = (i + randint(1, b, (n,))) % b   # uniform over the b - 1 others
        start  = randint(0, t, (n,))
    """
    where = generator.device if generator is not None else torch.device("cpu")
    shape = (num_cycles,)
    i = torch.randint(0, b, shape, generator=generator, device=where)
    j = (i + torch.randint(1, b, shape, generator=generator, device=where)) % b
    start = torch.randint(0, t, shape, generator=generator, device=where)
    return i.to(device), j.to(device), start.to(device)


def tcc_loss(
    embs: torch.Tensor,
    frame_idxs: torch.Tensor,
    video_lens: torch.Tensor,
    *,
    loss_type: str,
    similarity: str,
    temperature: float,
    normalize_embeddings: bool,
    variance_lambda: float,
    huber_delta: float,
    label_smoothing: float,
    stochastic_matching: bool,
    num_cycles: int | None,
    normalize_indices: bool,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Mean TCC loss of embeddings (B, T, D) of frames ``frame_idxs`` (B, T) of videos
    with ``video_lens`` (B,) frames each (see the module docstring for the settings).

    The settings are ``TCCLossConfig``'s fields, validated there (their one set of
    defaults and bounds: ``tcc_loss(e, i, n, **TCCLossConfig().model_dump())``); here
    only the names are looked up. ``num_cycles`` (None: B*T) and ``generator`` only
    matter with ``stochastic_matching``; the deterministic loss uses no randomness."""
    if embs.ndim != 3 or embs.shape[0] < 2:
        raise XirlError(f"TCC needs embeddings (B >= 2, T, D), got {tuple(embs.shape)}")
    if tuple(frame_idxs.shape) != tuple(embs.shape[:2]) or video_lens.shape != embs.shape[:1]:
        raise XirlError(
            f"frame_idxs {tuple(frame_idxs.shape)} and video_lens {tuple(video_lens.shape)} "
            f"must be (B, T) = {tuple(embs.shape[:2])} and (B,)"
        )
    sim_fn, per_dim = SIMILARITIES.get(similarity)
    score = LOSS_TYPES.get(loss_type)
    weights = {
        "variance_lambda": variance_lambda,
        "huber_delta": huber_delta,
        "label_smoothing": label_smoothing,
    }

    b, t, d = embs.shape
    if normalize_embeddings:
        embs = F.normalize(embs, dim=-1)
    scale = temperature * (d if per_dim and not normalize_embeddings else 1)

    def sim(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return sim_fn(x, y) / scale

    steps = frame_idxs.to(embs.dtype)
    if normalize_indices:
        steps = steps / video_lens.to(embs.dtype).unsqueeze(-1)

    if stochastic_matching:
        n = num_cycles if num_cycles is not None else b * t
        i, j, start = draw_cycles(b, t, n, generator, embs.device)
        emb_i, emb_j = embs[i], embs[j]  # (N, T, D)
        query = embs[i, start].unsqueeze(-2)  # (N, 1, D): each cycle's start frame
        alpha = sim(query, emb_j).softmax(dim=-1)  # (N, 1, T)
        logits = sim(alpha @ emb_j, emb_i).squeeze(-2)  # (N, T)
        return score(logits, steps[i], start, **weights)

    i, j = torch.nonzero(~torch.eye(b, dtype=torch.bool, device=embs.device), as_tuple=True)
    emb_i, emb_j = embs[i], embs[j]  # (P, T, D), P = B(B-1) ordered pairs
    alpha = sim(emb_i, emb_j).softmax(dim=-1)
    logits = sim(alpha @ emb_j, emb_i)  # (P, T, T): row r is the cycle starting at r
    p = len(i)
    # Flatten to P*T cycles: row r of pair k scores against steps[i_k] with label r.
    row_steps = steps[i].unsqueeze(-2).expand(p, t, t).reshape(p * t, t)
    labels = torch.arange(t, device=embs.device).repeat(p)
    return score(logits.reshape(p * t, t), row_steps, labels, **weights)
