"""The vectorised TCC loss against hand computations and slow loops over pairs/rows/cycles."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import pytest
import torch
import torch.nn.functional as F
from pydantic import ValidationError

from xirl_core.config.losses import TCCLossConfig
from xirl_core.errors import XirlError
from xirl_core.losses.tcc import LOSS_TYPES, draw_cycles, tcc_loss


def settings(**changes: Any) -> dict[str, Any]:
    """The loss's settings, validated: TCCLossConfig's defaults (the one set) with the
    reference's temperature 1.0, which the hand computations below assume."""
    return TCCLossConfig(**{"temperature": 1.0, **changes}).model_dump()


def reference_tcc(embs, idxs, lens, settings: dict[str, Any], cycles=None) -> torch.Tensor:
    """The definition (docs/design/method.md, "The TCC loss"), one cycle (i, j, start
    row) at a time; ``cycles`` defaults to the deterministic set, every row of every
    ordered pair."""
    o = SimpleNamespace(**settings)
    b, t, d = embs.shape
    if cycles is None:
        cycles = [(i, j, r) for i in range(b) for j in range(b) if i != j for r in range(t)]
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
    for i, j, r in cycles:
        alpha = torch.softmax(sim(embs[i][r : r + 1], embs[j])[0], dim=0)
        logits = sim((alpha @ embs[j]).unsqueeze(0), embs[i])[0]
        steps = idxs[i].to(embs.dtype)
        if o.normalize_indices:
            steps = steps / lens[i]
        beta = torch.softmax(logits, dim=0)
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
            rows.append(-(target * torch.log_softmax(logits, dim=0)).sum())
    return torch.stack(rows).mean()


def replay_cycles(b, t, n, seed):
    """The cycles a generator seeded ``seed`` draws, in draw_cycles' documented order,
    written out here independently: all i, then all j offsets, then all start rows."""
    g = torch.Generator().manual_seed(seed)
    i = torch.randint(0, b, (n,), generator=g)
    j = (i + torch.randint(1, b, (n,), generator=g)) % b
    start = torch.randint(0, t, (n,), generator=g)
    return list(zip(i.tolist(), j.tolist(), start.tolist(), strict=True))


def batch(b=3, t=5, d=4, seed=0, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    embs = torch.randn(b, t, d, generator=g, dtype=dtype)
    lens = torch.tensor([12, 9, 15, 20][:b])
    idxs = torch.stack([torch.sort(torch.randperm(int(n), generator=g)[:t]).values for n in lens])
    return embs, idxs, lens


def identical_pair():
    """B = 2 identical videos, T = 2 frames at 0 and 1 of 2, D = 1, embeddings 0 and 1,
    and the softmax weight a return from frame 0 gives to the far frame 1 (by symmetry
    also what a return from frame 1 gives to frame 0)."""
    embs = torch.tensor([[[0.0], [1.0]], [[0.0], [1.0]]], dtype=torch.float64)
    idxs = torch.tensor([[0, 1], [0, 1]])
    lens = torch.tensor([2, 2])
    a = 1 / (1 + math.exp(-1))  # softmax([0, -1])[0]
    v0 = 1 - a  # soft nearest neighbour of frame 0
    beta_far = 1 / (1 + math.exp((1 - v0) ** 2 - v0**2))
    return embs, idxs, lens, beta_far


def test_hand_computed_value():
    embs, idxs, lens, beta_far = identical_pair()
    expected = (beta_far * 0.5) ** 2  # mu_0 = beta_far * step 0.5, target 0; row 1 symmetric
    assert tcc_loss(embs, idxs, lens, **settings()).item() == pytest.approx(expected, rel=1e-12)


def test_hand_computed_value_with_raw_indices():
    # Raw indices: steps are 0 and 1 (not 0 and 0.5), and the video lengths do not enter.
    embs, idxs, lens, beta_far = identical_pair()
    for lens in (torch.tensor([2, 2]), torch.tensor([7, 3])):
        mse = tcc_loss(embs, idxs, lens, **settings(normalize_indices=False))
        assert mse.item() == pytest.approx(beta_far**2, rel=1e-12)
        huber = tcc_loss(
            embs, idxs, lens, **settings(normalize_indices=False, loss_type="regression_huber")
        )
        assert beta_far > 0.1  # so Huber is in its linear part
        assert huber.item() == pytest.approx(0.1 * (beta_far - 0.05), rel=1e-12)


def test_hand_computed_value_stochastic():
    # Every cycle of the identical pair (either video, either start) loses the same, so
    # the value is known whatever the draws.
    embs, idxs, lens, beta_far = identical_pair()
    for seed, n in [(0, None), (1, 1), (2, 7)]:
        g = torch.Generator().manual_seed(seed)
        o = settings(stochastic_matching=True, num_cycles=n)
        loss = tcc_loss(embs, idxs, lens, **o, generator=g)
        assert loss.item() == pytest.approx((beta_far * 0.5) ** 2, rel=1e-12)


@pytest.mark.parametrize("loss_type", sorted(LOSS_TYPES))
@pytest.mark.parametrize(
    ("similarity", "normalize", "temperature"),
    [("l2", False, 1.0), ("l2", True, 0.1), ("cosine", True, 0.5), ("cosine", False, 1.0)],
)
def test_matches_the_slow_reference(loss_type, similarity, normalize, temperature):
    embs, idxs, lens = batch()
    o = settings(
        loss_type=loss_type,
        similarity=similarity,
        temperature=temperature,
        normalize_embeddings=normalize,
        huber_delta=0.05,
    )
    fast = tcc_loss(embs, idxs, lens, **o)
    assert fast.item() == pytest.approx(reference_tcc(embs, idxs, lens, o).item(), rel=1e-6)


@pytest.mark.parametrize("loss_type", sorted(LOSS_TYPES))
def test_raw_indices_match_the_slow_reference(loss_type):
    embs, idxs, lens = batch()
    o = settings(loss_type=loss_type, normalize_indices=False, huber_delta=2.0)
    fast = tcc_loss(embs, idxs, lens, **o)
    assert fast.item() == pytest.approx(reference_tcc(embs, idxs, lens, o).item(), rel=1e-6)


@pytest.mark.parametrize("loss_type", sorted(LOSS_TYPES))
@pytest.mark.parametrize(
    ("similarity", "normalize", "temperature", "num_cycles", "raw"),
    [("l2", False, 1.0, None, False), ("l2", True, 0.1, 7, True), ("cosine", True, 0.5, 40, False)],
)
def test_stochastic_matches_the_slow_reference_on_the_same_draws(
    loss_type, similarity, normalize, temperature, num_cycles, raw
):
    embs, idxs, lens = batch()
    o = settings(
        loss_type=loss_type,
        similarity=similarity,
        temperature=temperature,
        normalize_embeddings=normalize,
        normalize_indices=not raw,
        huber_delta=0.05,
        stochastic_matching=True,
        num_cycles=num_cycles,
    )
    g = torch.Generator().manual_seed(3)
    fast = tcc_loss(embs, idxs, lens, **o, generator=g)
    cycles = replay_cycles(3, 5, num_cycles or 3 * 5, seed=3)
    slow = reference_tcc(embs, idxs, lens, o, cycles=cycles)
    assert fast.item() == pytest.approx(slow.item(), rel=1e-6)


def test_drawn_cycles_pair_distinct_videos_uniformly():
    g = torch.Generator().manual_seed(0)
    i, j, start = draw_cycles(4, 5, 6000, g)
    assert i.dtype == j.dtype == start.dtype == torch.int64 and i.shape == (6000,)
    assert (i != j).all() and i.min() == j.min() == start.min() == 0
    assert i.max() == j.max() == 3 and start.max() == 4
    pairs = torch.bincount(i * 4 + j, minlength=16).view(4, 4)
    assert (pairs.diagonal() == 0).all()
    off = pairs[~torch.eye(4, dtype=torch.bool)].double()
    assert (off - 500).abs().max() < 100  # 12 ordered pairs, ~500 each
    # The same seed replays the same cycles (what the reference test relies on).
    again = draw_cycles(4, 5, 6000, torch.Generator().manual_seed(0))
    assert all(torch.equal(x, y) for x, y in zip((i, j, start), again, strict=True))


def test_stochastic_seed_fixes_the_value():
    embs, idxs, lens = batch()

    def loss(seed, g=None):
        g = g or torch.Generator().manual_seed(seed)
        o = settings(stochastic_matching=True)
        return tcc_loss(embs, idxs, lens, **o, generator=g).item()

    assert loss(5) == loss(5)
    assert loss(5) != loss(6)
    g = torch.Generator().manual_seed(5)
    assert loss(None, g) != loss(None, g)  # the generator advances between batches


def test_aligned_videos_score_better_than_shuffled():
    t = 10
    line = torch.linspace(0, 3, t).unsqueeze(-1) * torch.ones(1, 8)  # a trajectory in R^8
    aligned = torch.stack([line, line + 0.01, line - 0.01, line.clone()])
    perm = torch.randperm(t, generator=torch.Generator().manual_seed(0))
    shuffled = aligned.clone()
    shuffled[1:] = aligned[1:, perm]
    idxs = torch.arange(t).expand(4, t)
    lens = torch.full((4,), t)
    o = settings(temperature=0.1)
    assert tcc_loss(aligned, idxs, lens, **o) < 0.5 * tcc_loss(shuffled, idxs, lens, **o)
    # Stochastic too, on the same draws for both (the shuffle keeps video 0 as is).
    o = settings(temperature=0.1, stochastic_matching=True, num_cycles=200)
    for seed in range(3):
        good = tcc_loss(aligned, idxs, lens, **o, generator=torch.Generator().manual_seed(seed))
        bad = tcc_loss(shuffled, idxs, lens, **o, generator=torch.Generator().manual_seed(seed))
        assert good < 0.5 * bad


def test_gradient_flows_to_every_embedding():
    embs, idxs, lens = batch(dtype=torch.float32)
    embs.requires_grad_(True)
    for loss_type in LOSS_TYPES:
        embs.grad = None
        tcc_loss(embs, idxs, lens, **settings(loss_type=loss_type)).backward()
        assert torch.isfinite(embs.grad).all() and (embs.grad.abs().sum(-1) > 0).all()


@pytest.mark.parametrize("loss_type", sorted(LOSS_TYPES))
def test_stochastic_gradients_are_finite_and_reach_every_embedding(loss_type):
    # 200 cycles over 3 videos: every video is some cycle's i and j, and the softmaxes
    # reach every frame of both.
    embs, idxs, lens = batch(dtype=torch.float32)
    embs.requires_grad_(True)
    g = torch.Generator().manual_seed(0)
    o = settings(stochastic_matching=True, loss_type=loss_type, num_cycles=200)
    loss = tcc_loss(embs, idxs, lens, **o, generator=g)
    loss.backward()
    assert torch.isfinite(loss) and torch.isfinite(embs.grad).all()
    assert (embs.grad.abs().sum(-1) > 0).all()
    zeros = torch.zeros(2, 3, 4, requires_grad=True)  # collapsed: var hits its clamp
    tcc_loss(
        zeros,
        torch.arange(3).expand(2, 3),
        torch.tensor([3, 3]),
        **settings(stochastic_matching=True, loss_type=loss_type),
        generator=g,
    ).backward()
    assert torch.isfinite(zeros.grad).all()


def test_identical_embeddings_have_finite_gradients():
    embs = torch.zeros(2, 3, 4, requires_grad=True)
    tcc_loss(embs, torch.arange(3).expand(2, 3), torch.tensor([3, 3]), **settings()).backward()
    assert torch.isfinite(embs.grad).all()


def test_the_algorithm_passes_its_settings_and_generator():
    from xirl_core.algos.base import VideoBatch
    from xirl_core.algos.tcc import TCC

    embs, idxs, lens = batch()
    vb = VideoBatch(frames=torch.zeros(3, 5, 3, 2, 2), frame_idxs=idxs, num_frames=lens)
    o = settings(loss_type="classification", stochastic_matching=True, num_cycles=9)
    got = TCC(**o, generator=torch.Generator().manual_seed(4))._loss(embs, vb)
    want = tcc_loss(embs, idxs, lens, **o, generator=torch.Generator().manual_seed(4))
    assert got.item() == want.item()
    defaults = TCCLossConfig().model_dump()  # the one set of defaults: temperature 0.1
    assert defaults["temperature"] == 0.1
    assert TCC(**defaults)._loss(embs, vb).item() == tcc_loss(embs, idxs, lens, **defaults).item()


def test_bad_shapes_and_names_are_refused():
    embs, idxs, lens = batch()
    with pytest.raises(XirlError, match=r"TCC needs embeddings \(B >= 2, T, D\), got \(1, 5, 4\)"):
        tcc_loss(embs[:1], idxs[:1], lens[:1], **settings())
    with pytest.raises(XirlError, match="must be"):
        tcc_loss(embs, idxs[:, :2], lens, **settings())
    with pytest.raises(XirlError, match="unknown TCC similarity 'dot'; known: l2, cosine"):
        tcc_loss(embs, idxs, lens, **{**settings(), "similarity": "dot"})
    with pytest.raises(XirlError, match="unknown TCC loss type 'mse'; known: regression_mse"):
        tcc_loss(embs, idxs, lens, **{**settings(), "loss_type": "mse"})


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("temperature", 0.0),
        ("temperature", -1.0),
        ("temperature", float("nan")),
        ("num_cycles", 0),
        ("num_cycles", -3),
        ("num_cycles", 2.5),
        ("loss_type", "mse"),
        ("similarity", "dot"),
    ],
)
def test_bad_settings_are_refused_once_by_the_config(key, value):
    with pytest.raises(ValidationError, match=key):
        TCCLossConfig(**{key: value})
