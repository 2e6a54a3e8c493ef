"""Encoder registry and the small CNN: shapes, parameters, BatchNorm modes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from xirl_core.models import ENCODERS, Embedder, SmallCNN


@pytest.mark.parametrize("size", [32, 64, 128])
def test_small_cnn_shapes(size):
    net = ENCODERS["small_cnn"](embedding_dim=32, width=8, depth=4)
    assert net(torch.rand(6, 3, size, size)).shape == (6, 32)
    assert net.embedding_dim == 32


def test_width_and_embedding_are_parameters():
    small = SmallCNN(embedding_dim=8, width=4, depth=3)
    large = SmallCNN(embedding_dim=8, width=16, depth=3)
    count = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    assert count(large) > 4 * count(small)
    assert small(torch.rand(2, 3, 32, 32)).shape == (2, 8)
    with pytest.raises(ValueError, match="must be >= 1"):
        SmallCNN(width=0)


def test_batchnorm_trains_on_the_batch_and_embeds_per_frame_in_eval():
    torch.manual_seed(0)
    net = SmallCNN(embedding_dim=4, width=4, depth=2)
    x = torch.rand(8, 3, 16, 16)
    net.train()
    together = net(x)
    assert not torch.allclose(together[:1], net(x[:1].expand(2, -1, -1, -1))[:1])
    embedder = Embedder(net, image_size=16)
    assert not net.training
    frames = (np.random.default_rng(0).random((8, 16, 16, 3)) * 255).astype(np.uint8)
    all_at_once = embedder.embed(frames)
    one_by_one = torch.cat([embedder.embed(frames[i : i + 1]) for i in range(8)])
    assert torch.allclose(all_at_once, one_by_one, atol=1e-5)
    assert torch.allclose(embedder.embed(frames, batch_size=3), all_at_once, atol=1e-5)
    assert embedder.embed(frames[:0]).shape == (0, 4)


def test_gradients_reach_every_parameter():
    net = SmallCNN(embedding_dim=4, width=4, depth=3)
    net(torch.rand(4, 3, 32, 32)).pow(2).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in net.parameters())
