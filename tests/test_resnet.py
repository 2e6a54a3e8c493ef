"""ResNet-18 encoder: torchvision's layout, loading an ImageNet checkpoint, finding one."""

from __future__ import annotations

import pytest
import torch

from xirl_core.errors import XirlError
from xirl_core.models.encoders import ENCODERS
from xirl_core.models.resnet import ResNet18, find_imagenet_checkpoint, load_imagenet_weights

# torchvision resnet18: every conv weight of the backbone (name, shape), in order. Each
# conv is followed by a BatchNorm named as in BN_OF below.
CONVS = [
    ("conv1.weight", (64, 3, 7, 7)),
    ("layer1.0.conv1.weight", (64, 64, 3, 3)),
    ("layer1.0.conv2.weight", (64, 64, 3, 3)),
    ("layer1.1.conv1.weight", (64, 64, 3, 3)),
    ("layer1.1.conv2.weight", (64, 64, 3, 3)),
    ("layer2.0.conv1.weight", (128, 64, 3, 3)),
    ("layer2.0.conv2.weight", (128, 128, 3, 3)),
    ("layer2.0.downsample.0.weight", (128, 64, 1, 1)),
    ("layer2.1.conv1.weight", (128, 128, 3, 3)),
    ("layer2.1.conv2.weight", (128, 128, 3, 3)),
    ("layer3.0.conv1.weight", (256, 128, 3, 3)),
    ("layer3.0.conv2.weight", (256, 256, 3, 3)),
    ("layer3.0.downsample.0.weight", (256, 128, 1, 1)),
    ("layer3.1.conv1.weight", (256, 256, 3, 3)),
    ("layer3.1.conv2.weight", (256, 256, 3, 3)),
    ("layer4.0.conv1.weight", (512, 256, 3, 3)),
    ("layer4.0.conv2.weight", (512, 512, 3, 3)),
    ("layer4.0.downsample.0.weight", (512, 256, 1, 1)),
    ("layer4.1.conv1.weight", (512, 512, 3, 3)),
    ("layer4.1.conv2.weight", (512, 512, 3, 3)),
]
BN_OF = {"conv1": "bn1", "conv2": "bn2", "downsample.0": "downsample.1"}
BN_TENSORS = ("weight", "bias", "running_mean", "running_var")
BACKBONE_PARAMS = 11_689_512 - 513_000  # torchvision resnet18 minus fc (512 * 1000 + 1000)


def bn_prefix(conv_key: str) -> str:
    stem = conv_key.removesuffix(".weight")
    for conv, bn in BN_OF.items():
        if stem == conv or stem.endswith("." + conv):
            return stem[: len(stem) - len(conv)] + bn
    raise AssertionError(conv_key)


def torchvision_layout(with_num_batches_tracked: bool = True) -> dict[str, tuple[int, ...]]:
    """Backbone key -> shape of torchvision's resnet18 state dict (no fc)."""
    layout: dict[str, tuple[int, ...]] = {}
    for key, shape in CONVS:
        layout[key] = shape
        prefix = bn_prefix(key)
        for name in BN_TENSORS:
            layout[f"{prefix}.{name}"] = (shape[0],)
        if with_num_batches_tracked:
            layout[f"{prefix}.num_batches_tracked"] = ()
    return layout


def fake_checkpoint(seed: int = 0, with_num_batches_tracked: bool = False) -> dict:
    """A state dict with torchvision's names, random values and the 1000-way fc."""
    gen = torch.Generator().manual_seed(seed)
    state = {}
    for key, shape in torchvision_layout(with_num_batches_tracked).items():
        if key.endswith("num_batches_tracked"):
            state[key] = torch.tensor(7)
        elif key.endswith("running_var"):
            state[key] = torch.rand(shape, generator=gen) + 0.5
        else:
            state[key] = torch.randn(shape, generator=gen)
    state["fc.weight"] = torch.randn(1000, 512, generator=gen)
    state["fc.bias"] = torch.randn(1000, generator=gen)
    return state


def backbone_state(model: ResNet18) -> dict[str, torch.Tensor]:
    return {k: v for k, v in model.state_dict().items() if not k.startswith("head.")}


def test_backbone_names_and_shapes_match_torchvision():
    model = ResNet18()
    state = backbone_state(model)
    assert {k: tuple(v.shape) for k, v in state.items()} == torchvision_layout()
    assert len(state) == 120
    convs = [k for k, v in state.items() if v.dim() == 4]
    assert [(k, tuple(state[k].shape)) for k in convs] == CONVS
    assert state["layer2.0.downsample.0.weight"].shape == (128, 64, 1, 1)
    backbone = sum(p.numel() for n, p in model.named_parameters() if not n.startswith("head."))
    assert backbone == BACKBONE_PARAMS == 11_176_512
    assert not any(k.startswith("fc.") for k in model.state_dict())
    assert model.head.in_features == model.feature_dim == 512
    assert model.head.out_features == model.embedding_dim == 32
    assert ENCODERS["resnet18"] is ResNet18


def test_init_as_torchvision():
    torch.manual_seed(0)
    model = ResNet18(width=16)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            assert torch.all(m.weight == 1) and torch.all(m.bias == 0)
    # kaiming_normal_, fan_out, relu: std = sqrt(2 / (out_channels * k * k)).
    w = model.layer1[0].conv1.weight
    expected = (2 / (w.shape[0] * 9)) ** 0.5
    assert abs(w.std().item() / expected - 1) < 0.1
    bound = 1 / model.feature_dim**0.5  # nn.Linear's default init
    assert model.head.weight.abs().max() <= bound


@pytest.mark.parametrize("with_num_batches_tracked", [False, True])
def test_checkpoint_loads_into_backbone_and_leaves_head(tmp_path, with_num_batches_tracked):
    path = tmp_path / "resnet18-abc.pth"
    saved = fake_checkpoint(with_num_batches_tracked=with_num_batches_tracked)
    torch.save(saved, path)
    model = ResNet18(embedding_dim=8)
    head_before = {k: v.clone() for k, v in model.head.state_dict().items()}
    load_imagenet_weights(model, path)
    state = model.state_dict()
    for key, value in saved.items():
        if key.startswith("fc."):
            continue
        assert torch.equal(state[key], value), key
    for key, value in head_before.items():
        assert torch.equal(model.head.state_dict()[key], value)
    # Nested under "state_dict" (a training checkpoint) works too.
    nested = tmp_path / "nested.pth"
    torch.save({"state_dict": fake_checkpoint(seed=1), "epoch": 3}, nested)
    load_imagenet_weights(model, nested)
    assert torch.equal(model.conv1.weight, fake_checkpoint(seed=1)["conv1.weight"])


@pytest.mark.parametrize("size", [112, 64])
def test_output_shapes(size):
    model = ResNet18(embedding_dim=16).eval()
    with torch.no_grad():
        assert model(torch.rand(2, 3, size, size)).shape == (2, 16)
        assert model.features(torch.rand(2, 3, size, size)).shape == (2, 512)


@pytest.mark.parametrize(("width", "depth", "feature_dim"), [(8, 4, 64), (16, 2, 32), (4, 1, 4)])
def test_width_and_depth_set_feature_dim(width, depth, feature_dim):
    model = ENCODERS["resnet18"](embedding_dim=5, width=width, depth=depth)
    assert model.feature_dim == feature_dim
    assert model(torch.rand(2, 3, 32, 32)).shape == (2, 5)
    assert model.features(torch.rand(2, 3, 32, 32)).shape == (2, feature_dim)
    assert not hasattr(model, f"layer{depth + 1}")


def test_bad_sizes_are_refused():
    for kwargs in ({"depth": 0}, {"depth": 5}, {"width": 0}, {"embedding_dim": 0}):
        with pytest.raises(ValueError, match="depth in 1..4"):
            ResNet18(**kwargs)


def test_gradients_reach_every_parameter():
    model = ResNet18(embedding_dim=4, width=4)
    model(torch.rand(2, 3, 32, 32)).pow(2).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())


def test_checkpoint_that_does_not_fit_is_refused(tmp_path):
    path = tmp_path / "resnet18-abc.pth"
    torch.save(fake_checkpoint(), path)
    narrow = ResNet18(width=32)
    before = {k: v.clone() for k, v in narrow.state_dict().items()}
    with pytest.raises(XirlError, match="fits only width 64, depth 4") as info:
        load_imagenet_weights(narrow, path)
    assert str(path) in str(info.value) and "conv1.weight" in str(info.value)
    assert "\n" not in str(info.value)
    assert all(torch.equal(v, before[k]) for k, v in narrow.state_dict().items())
    with pytest.raises(XirlError, match="unexpected layer4"):
        load_imagenet_weights(ResNet18(depth=3), path)
    partial = fake_checkpoint()
    del partial["layer3.1.bn2.running_var"]
    torch.save(partial, path)
    with pytest.raises(XirlError, match="missing layer3.1.bn2.running_var"):
        load_imagenet_weights(ResNet18(), path)


def test_unreadable_checkpoint_is_refused(tmp_path):
    corrupt = tmp_path / "resnet18-bad.pth"
    corrupt.write_bytes(b"not a checkpoint at all")
    with pytest.raises(XirlError, match="cannot read ResNet-18 checkpoint") as info:
        load_imagenet_weights(ResNet18(width=4), corrupt)
    assert str(corrupt) in str(info.value) and "\n" not in str(info.value)
    truncated = tmp_path / "resnet18-truncated.pth"
    torch.save(fake_checkpoint(), truncated)
    truncated.write_bytes(truncated.read_bytes()[:1000])
    with pytest.raises(XirlError, match="cannot read"):
        load_imagenet_weights(ResNet18(width=4), truncated)
    with pytest.raises(XirlError, match="cannot read"):
        load_imagenet_weights(ResNet18(width=4), tmp_path / "absent.pth")
    not_a_state_dict = tmp_path / "list.pth"
    torch.save([1, 2, 3], not_a_state_dict)
    with pytest.raises(XirlError, match="not a state dict"):
        load_imagenet_weights(ResNet18(width=4), not_a_state_dict)


def test_find_checkpoint_in_hub_cache(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "hub"))
    assert find_imagenet_checkpoint() is None
    checkpoints = tmp_path / "hub" / "checkpoints"
    checkpoints.mkdir(parents=True)
    (checkpoints / "resnet50-xyz.pth").write_bytes(b"")
    assert find_imagenet_checkpoint() is None
    (checkpoints / "resnet18-def.pth").write_bytes(b"")
    (checkpoints / "resnet18-abc.pth").write_bytes(b"")
    assert find_imagenet_checkpoint() == checkpoints / "resnet18-abc.pth"
    explicit = tmp_path / "mine.pth"
    explicit.write_bytes(b"")
    assert find_imagenet_checkpoint(explicit) == explicit
    with pytest.raises(XirlError, match="ResNet-18 checkpoint not found: .*absent.pth"):
        find_imagenet_checkpoint(tmp_path / "absent.pth")
    with pytest.raises(XirlError, match="not found"):
        find_imagenet_checkpoint(checkpoints)  # a folder is not a checkpoint


def test_bf16_autocast_channels_last_matches_fp32():
    torch.manual_seed(0)
    model = ResNet18(embedding_dim=8, width=16)
    model.train()
    with torch.no_grad():  # give BatchNorm realistic running statistics
        for _ in range(3):
            model(torch.rand(4, 3, 32, 32))
    model.eval()
    x = torch.rand(2, 3, 32, 32)
    with torch.no_grad():
        reference = model(x)
        model_cl = model.to(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            fast = model_cl(x.contiguous(memory_format=torch.channels_last))
    assert fast.shape == (2, 8) and torch.isfinite(fast).all()
    error = (fast.float() - reference).norm() / reference.norm()
    assert error < 0.05, error.item()
