"""The vectorised TCC loss against a hand computation and a slow loop over pairs/rows."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from xirl_core.errors import XirlError
from xirl_core.losses.tcc import LOSS_TYPES, TCCOptions, tcc_loss


def reference_tcc(embs, idxs, lens, o: TCCOptions) -> torch.Tensor:
    """The spec's definition, one pair and one row at a time."""
    b, t, d = embs.shape
    if o.normalize_embeddings:
        embs = F.normalize(embs, dim=-1)

    def sim(x, y):
        out = torch.zeros(len(x), len(y), dtype=embs.dtype)
        for p in range(len(x)):
            for q in range(len(y)):
                if o.similarity == "l2":
                    out[p, q] = -((x[p] - y[q]) ** 2).sum()
                else:
                    out[p, q] = (x[p] * y[q]).sum()
        if o.similarity == "l2" and not o.normalize_embeddings:
            out = out / d
        return out / o.temperature

    rows = []
    for i in range(b):
        for j in range(b):
            if i == j:
                continue
            alpha = torch.softmax(sim(embs[i], embs[j]), dim=1)
            logits = sim(alpha @ embs[j], embs[i])
            steps = idxs[i].to(embs.dtype) / lens[i]
            for r in range(t):
                beta = torch.softmax(logits[r], dim=0)
                mu = (beta * steps).sum()
                err = mu - steps[r]
                if o.loss_type == "regression_mse":
                    rows.append(err**2)
                elif o.loss_type == "regression_mse_var":
                    log_var = torch.log((beta * (steps - mu) ** 2).sum())
                    rows.append(torch.exp(-log_var) * err**2 + o.variance_lambda * log_var)
                elif o.loss_type == "regression_huber":
                    a = err.abs()
                    delta = o.huber_delta
                    rows.append(0.5 * a**2 if a <= delta else delta * (a - 0.5 * delta))
                else:
                    target = torch.full((t,), o.label_smoothing / t, dtype=embs.dtype)
                    target[r] += 1 - o.label_smoothing
                    rows.append(-(target * torch.log_softmax(logits[r], dim=0)).sum())
    return torch.stack(rows).mean()


def batch(b=3, t=5, d=4, seed=0, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    embs = torch.randn(b, t, d, generator=g, dtype=dtype)
    lens = torch.tensor([12, 9, 15, 20][:b])
    idxs = torch.stack([torch.sort(torch.randperm(int(n), generator=g)[:t]).values for n in lens])
    return embs, idxs, lens


def test_hand_computed_value():
    # B = 2 identical videos, T = 2 frames at 0 and 1 of 2, D = 1, embeddings 0 and 1.
    embs = torch.tensor([[[0.0], [1.0]], [[0.0], [1.0]]], dtype=torch.float64)
    idxs = torch.tensor([[0, 1], [0, 1]])
    lens = torch.tensor([2, 2])
    a = 1 / (1 + math.exp(-1))  # softmax([0, -1])[0]
    v0 = 1 - a  # soft nearest neighbour of frame 0
    beta_far = 1 / (1 + math.exp((1 - v0) ** 2 - v0**2))
    expected = (beta_far * 0.5) ** 2  # mu_0 = beta_far * step 0.5, target 0; row 1 symmetric
    assert tcc_loss(embs, idxs, lens).item() == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("loss_type", sorted(LOSS_TYPES))
@pytest.mark.parametrize(
    ("similarity", "normalize", "temperature"),
    [("l2", False, 1.0), ("l2", True, 0.1), ("cosine", True, 0.5), ("cosine", False, 1.0)],
)
def test_matches_the_slow_reference(loss_type, similarity, normalize, temperature):
    embs, idxs, lens = batch()
    o = TCCOptions(
        loss_type=loss_type,
        similarity=similarity,
        temperature=temperature,
        normalize_embeddings=normalize,
        huber_delta=0.05,
    )
    fast = tcc_loss(embs, idxs, lens, o)
    assert fast.item() == pytest.approx(reference_tcc(embs, idxs, lens, o).item(), rel=1e-6)


def test_aligned_videos_score_better_than_shuffled():
    t = 10
    line = torch.linspace(0, 3, t).unsqueeze(-1) * torch.ones(1, 8)  # a trajectory in R^8
    aligned = torch.stack([line, line + 0.01, line - 0.01, line.clone()])
    perm = torch.randperm(t, generator=torch.Generator().manual_seed(0))
    shuffled = aligned.clone()
    shuffled[1:] = aligned[1:, perm]
    idxs = torch.arange(t).expand(4, t)
    lens = torch.full((4,), t)
    o = TCCOptions(temperature=0.1)
    assert tcc_loss(aligned, idxs, lens, o) < 0.5 * tcc_loss(shuffled, idxs, lens, o)


def test_gradient_flows_to_every_embedding():
    embs, idxs, lens = batch(dtype=torch.float32)
    embs.requires_grad_(True)
    for loss_type in LOSS_TYPES:
        embs.grad = None
        tcc_loss(embs, idxs, lens, TCCOptions(loss_type=loss_type)).backward()
        assert torch.isfinite(embs.grad).all() and (embs.grad.abs().sum(-1) > 0).all()


def test_identical_embeddings_have_finite_gradients():
    embs = torch.zeros(2, 3, 4, requires_grad=True)
    tcc_loss(embs, torch.arange(3).expand(2, 3), torch.tensor([3, 3])).backward()
    assert torch.isfinite(embs.grad).all()


def test_bad_shapes_and_names_are_refused():
    embs, idxs, lens = batch()
    with pytest.raises(XirlError, match=r"TCC needs embeddings \(B >= 2, T, D\), got \(1, 5, 4\)"):
        tcc_loss(embs[:1], idxs[:1], lens[:1])
    with pytest.raises(XirlError, match="must be"):
        tcc_loss(embs, idxs[:, :2], lens)
    with pytest.raises(XirlError, match="unknown TCC similarity 'dot'"):
        tcc_loss(embs, idxs, lens, TCCOptions(similarity="dot"))
