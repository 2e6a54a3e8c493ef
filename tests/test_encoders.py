"""Encoder registry and the small CNN: shapes, parameters, BatchNorm modes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from xirl_core.models import ENCODERS, Embedder, SmallCNN
from xirl_core.preprocess import preprocess_frames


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


@pytest.mark.parametrize(
    ("encoder", "size", "depth"),
    [("small_cnn", 48, 4), ("small_cnn", 64, 4), ("small_cnn", 96, 5), ("small_cnn", 128, 5),
     ("small_cnn", 16, 2), ("resnet18", 112, None)],
)  # fmt: skip
def test_auto_depth_pools_a_map_of_at_most_4_px(encoder, size, depth):
    from xirl_core.config.pretrain import PretrainConfig

    config = PretrainConfig.model_validate(
        {"data": {"image_size": size}, "model": {"encoder": encoder}}
    )
    assert config.model.depth == depth  # resolved, so config.yaml records it
    if depth is not None:
        net = SmallCNN(embedding_dim=8, width=4, depth=depth)
        assert net.features(torch.rand(1, 3, size, size)).shape[-1] <= 4
    fixed = PretrainConfig.model_validate({"data": {"image_size": size}, "model": {"depth": 3}})
    assert fixed.model.depth == 3


def test_the_small_cnns_initial_spread_does_not_shrink_with_the_image_size():
    """What keeps TCC off its trivial loss at the start: the small CNN (cpu-small's) embeds
    the frames of a video about as far apart at 96-128 px as at 64 (at a fixed depth of 4
    they fall 2-3x, the larger map averaging the moving square away)."""
    from conftest import moving_square

    from xirl_core.config.layers import resolve_layers
    from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
    from xirl_core.encoder_runs import build_encoder
    from xirl_core.preprocess import frames_to_tensor

    def spread(size: int) -> float:
        config = resolve_layers(
            PretrainConfig, pretrain_preset("cpu-small"), {"data": {"image_size": size}}
        )
        torch.manual_seed(0)
        net = build_encoder(config.model).train()
        frames = np.concatenate(
            [moving_square(16, size, c) for c in ((220, 40, 40), (40, 200, 60))]
        )
        with torch.no_grad():
            embs = net(frames_to_tensor(torch.from_numpy(frames))).view(2, 16, -1)
        return float(((embs[:, :, None] - embs[:, None]) ** 2).mean())

    at_64 = spread(64)
    assert all(spread(size) > 0.8 * at_64 for size in (96, 112, 128))


@pytest.mark.parametrize("name", ["small_cnn", "resnet18"])
def test_embedder_runs_channels_last_with_the_plain_encoders_values(name):
    torch.manual_seed(0)
    net = ENCODERS[name](embedding_dim=8).eval()
    frames = (np.random.default_rng(1).random((3, 48, 48, 3)) * 255).astype(np.uint8)
    with torch.no_grad():
        plain = net(preprocess_frames(frames, 32).contiguous())
    embedder = Embedder(net, image_size=32)
    convs = [p for p in net.parameters() if p.dim() == 4]
    assert all(p.is_contiguous(memory_format=torch.channels_last) for p in convs)
    assert not all(p.is_contiguous() for p in convs)  # the layout did change
    assert torch.allclose(embedder.embed(frames), plain, atol=1e-5)
