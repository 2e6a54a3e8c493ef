"""The algorithm registry as a whole: every algorithm's settings, presets and hooks, the
encoders' shared API, and the per-algorithm tests' shared helpers (``algo_config``,
``trained_run``, ``steps_lower_the_loss``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from xirl_core.algos import ALGORITHMS, Algorithm
from xirl_core.config.layers import resolve_layers
from xirl_core.config.pretrain import PRETRAIN_PRESETS, PretrainConfig, pretrain_preset
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.samplers import FRAME_SAMPLERS, make_frame_sampler
from xirl_core.encoder_runs import build_encoder
from xirl_core.models.encoders import ENCODERS
from xirl_core.pretrain import pretrain
from xirl_core.pretrain.batches import fixed_batches
from xirl_core.pretrain.factory import build_algorithm
from xirl_core.reward import REWARD_KINDS, embed_goal, load_reward
from xirl_core.rl.reward_choice import reward_layer

CPU = torch.device("cpu")
NAMES = ("tcc", "tcn", "lifs", "goal-classifier", "imagenet", "simclr")
TRAINED = ("tcc", "tcn", "lifs", "goal-classifier", "simclr")

# A tiny, fast setting on top of an algorithm's cpu preset.
TINY = {
    "data": {"image_size": 16, "frames_per_video": 6, "videos_per_batch": 3, "load_workers": 1},
    "model": {"width": 4, "depth": 2},
    "optim": {"lr": 1e-3},
    "train": {
        "max_iters": 6,
        "log_every": 2,
        "eval_every": 3,
        "checkpoint_every": 3,
        "eval_batches": 1,
        "eval_videos": 3,
        "device": "cpu",
        "num_threads": 1,
    },
}


def algo_config(
    root: Path, algo: str, *layers: dict, sets: tuple[str, ...] = (), preset: str = "cpu"
) -> PretrainConfig:
    """The algorithm's ``preset`` with the tiny settings and ``root`` on top."""
    tiny = {**TINY, "data": {**TINY["data"], "root": str(root)}}
    if not ALGORITHMS[algo].trains:  # the ResNet-18 of ImageNet, untrained
        tiny = {"data": tiny["data"], "train": {**TINY["train"], "max_iters": 0}}
    return resolve_layers(PretrainConfig, pretrain_preset(preset, algo), tiny, *layers, sets=sets)


def trained_run(root: Path, algo: str, out: Path, *layers: dict) -> Path:
    """A tiny run of ``algo`` with its reward made (``embed_goal``)."""
    run = pretrain(algo_config(root, algo, *layers), out)
    embed_goal(run)
    return run


def fixed_batch(root: Path, config: PretrainConfig, videos: int = 4, frames: int = 8):
    """One un-augmented batch of the algorithm's sampler from the tiny dataset."""
    algo = build_algorithm(config)
    cache = FrameCache.load(root, "train", None, config.data.image_size)
    sampler = make_frame_sampler(algo.frame_sampler)
    (batch,) = fixed_batches(cache, sampler, videos, frames, 1, 0, CPU, algo.second_view)
    return batch


def steps_lower_the_loss(
    algo: Algorithm, encoder: torch.nn.Module, batch, steps: int = 1, lr: float = 1e-2
) -> tuple[float, float]:
    """The loss on ``batch`` before and after ``steps`` Adam steps on the encoder and the
    algorithm's modules (a loss with random draws is seeded the same for both)."""
    params = [*encoder.parameters(), *algo.modules.parameters()]
    opt = torch.optim.Adam(params, lr=lr)

    def loss() -> torch.Tensor:
        if algo.generator is not None:
            algo.generator.manual_seed(0)
        return algo.compute_loss(encoder, batch)["loss"]

    before = loss()
    for _ in range(steps):
        opt.zero_grad()
        loss().backward()
        opt.step()
    with torch.no_grad():
        return before.item(), loss().item()


def seeded_algo_and_encoder(config: PretrainConfig) -> tuple[Algorithm, torch.nn.Module]:
    algo = build_algorithm(config, generator=torch.Generator().manual_seed(0))
    torch.manual_seed(0)
    encoder = build_encoder(config.model)
    algo.setup(encoder)
    return algo, encoder


def test_the_registry_names_the_papers_algorithms():
    assert set(NAMES) <= set(ALGORITHMS) and ALGORITHMS["xirl"] is ALGORITHMS["tcc"]
    for name in NAMES:
        cls = ALGORITHMS[name]
        assert cls.name == name and cls.frame_sampler in FRAME_SAMPLERS
        assert cls.reward_kind in REWARD_KINDS
        for field_name, field in cls.loss_config.model_fields.items():  # help texts
            assert field.description, f"{name} loss.{field_name}"
        assert set(cls.presets) <= set(PRETRAIN_PRESETS)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("preset", ["paper", "cpu", "cpu-small"])
def test_every_preset_validates_and_round_trips(name, preset):
    config = resolve_layers(PretrainConfig, pretrain_preset(preset, name))
    assert config.algo == name and config.preset == preset
    assert PretrainConfig.from_yaml(config.to_yaml()) == config
    assert isinstance(config.loss, ALGORITHMS[name].loss_config)
    shared = resolve_layers(PretrainConfig, pretrain_preset(preset))  # TCC's
    assert config.optim == shared.optim and config.augment == shared.augment
    if preset != "paper" and name != "imagenet":
        assert config.model == shared.model.model_copy(update=ALGORITHMS[name].required_model)


def test_preset_values_per_algorithm():
    """The reference's values (paper) and our cpu choices, as in docs/design/baselines.md."""

    def get(preset: str, name: str) -> PretrainConfig:
        return resolve_layers(PretrainConfig, pretrain_preset(preset, name))

    table = {  # (frames per video, videos per batch, iterations), paper then cpu
        "tcc": ((40, 4, 4000), (32, 4, 3000)),
        "tcn": ((40, 4, 4000), (40, 4, 3000)),
        "lifs": ((15, 4, 8000), (15, 4, 3000)),
        "goal-classifier": ((15, 4, 6000), (15, 4, 3000)),
        "imagenet": ((40, 4, 0), (32, 4, 0)),
        "simclr": ((8, 16, 4000), (8, 8, 3000)),
    }
    for name, (paper, cpu) in table.items():
        for preset, row in (("paper", paper), ("cpu", cpu), ("cpu-small", cpu)):
            c = get(preset, name)
            assert (c.data.frames_per_video, c.data.videos_per_batch, c.train.max_iters) == row
    for preset in ("paper", "cpu", "cpu-small"):
        assert get(preset, "lifs").train.early_stopping_patience == 4
        assert get(preset, "tcc").train.early_stopping_patience is None
        assert get(preset, "goal-classifier").model.embedding_dim == 1
        imagenet = get(preset, "imagenet").model
        assert (imagenet.encoder, imagenet.init, imagenet.embedding_dim) == (
            "resnet18",
            "imagenet",
            None,
        )
        assert get(preset, "tcn").loss.temperature == 0.1
    assert get("paper", "imagenet").data.image_size == 112
    assert get("cpu", "imagenet").data.image_size == 112
    assert get("cpu-small", "imagenet").data.image_size == 64
    # the cpu baselines train the cpu preset's encoder, as TCC does
    assert {get("cpu", name).model.encoder for name in table} == {"resnet18"}
    assert get("cpu-small", "tcn").model.encoder == "small_cnn"
    assert get("paper", "tcc").loss.temperature == 1.0 and get("cpu", "tcc").loss.temperature == 0.1


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"algo": "tcn", "loss": {"loss_type": "mse"}}, "loss.loss_type"),
        ({"algo": "goal-classifier"}, "needs model.embedding_dim 1"),
        ({"algo": "imagenet", "model": {"encoder": "resnet18", "init": "imagenet"}}, "null"),
        (
            {
                "algo": "imagenet",
                "model": {"encoder": "resnet18", "init": "imagenet", "embedding_dim": None},
            },
            "algorithm imagenet does not train: max_iters must be 0",
        ),
        ({"train": {"early_stopping_patience": 2, "eval_batches": 0}}, "needs valid/loss"),
    ],
)
def test_what_an_algorithm_needs_is_checked_by_key(data, message):
    with pytest.raises(ValueError, match=message):
        PretrainConfig.model_validate(data)


def test_switching_the_algorithm_of_a_config_checks_its_loss():
    config = PretrainConfig()
    with pytest.raises(ValueError, match="not the loss settings of algorithm 'tcn'"):
        config.algo = "tcn"


OLD_TCC_CONFIG = """\
algo: tcc
preset: cpu
data: {root: data/xm96, embodiments: null, holdout: mediumstick, image_size: 64,
  frames_per_video: 32, videos_per_batch: 4, cache: true, cache_dir: null, load_workers: 2}
model: {encoder: small_cnn, width: null, depth: null, embedding_dim: 32, init: random,
  weights: null}
optim: {lr: 0.0001, weight_decay: 0.0001, betas: [0.9, 0.999]}
loss: {loss_type: regression_mse, similarity: l2, temperature: 0.1, normalize_embeddings: false,
  variance_lambda: 0.001, huber_delta: 0.1, label_smoothing: 0.1, stochastic_matching: false,
  num_cycles: null, normalize_indices: true}
augment:
  enabled: true
  crop: {p: 1.0, scale: [0.8, 1.0], ratio: [0.75, 1.333]}
  color_jitter: {p: 0.8, brightness: 0.4, contrast: 0.4, saturation: 0.1, hue: 0.1}
  gray: {p: 0.2}
  blur: {p: 0.2, kernel_at_112: 13, sigma: [1.0, 2.0]}
train: {max_iters: 3000, seed: 1, device: auto, num_threads: 1, log_every: 10, eval_every: 250,
  eval_batches: 4, checkpoint_every: 250, keep_checkpoints: 3, eval_videos: 20,
  precision: auto, channels_last: true, tensorboard: true}
"""


def test_a_tcc_config_written_before_the_baselines_loads_and_fingerprints_as_before():
    """The layout of runs/quality/*/config.yaml (TCC runs made before per-algorithm loss
    settings): loads, round-trips, and its fingerprint has exactly its own keys."""
    from xirl_core.config.base import flatten
    from xirl_core.config.pretrain import RESUMABLE_FIELDS

    config = PretrainConfig.from_yaml(OLD_TCC_CONFIG)
    assert config.algo == "tcc" and config.loss.temperature == 0.1
    assert PretrainConfig.from_yaml(config.to_yaml()) == config
    old = {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in flatten(yaml.safe_load(OLD_TCC_CONFIG)).items()
        if not any(k == r or k.startswith(f"{r}.") for r in RESUMABLE_FIELDS)
    }
    new = {k: list(v) if isinstance(v, tuple) else v for k, v in config.fingerprint().items()}
    assert new == old
    again = resolve_layers(
        PretrainConfig, pretrain_preset("cpu-small"), {"data": {"root": "data/xm96"}}
    )
    again = again.model_copy(update={"data": config.data, "train": config.train})
    # What a resume compares: the small-CNN recipe since differs in weight decay (0) and in a
    # depth resolved from the image size (the same 4 blocks at 64 px) only.
    changed = {"optim.weight_decay": (1e-4, 0.0), "model.depth": (None, 4)}
    before, now = config.fingerprint(), again.fingerprint()
    assert {k: (before[k], now[k]) for k in changed} == changed
    assert {k: v for k, v in now.items() if k not in changed} == {
        k: v for k, v in before.items() if k not in changed
    }


@pytest.mark.parametrize("name", ["small_cnn", "resnet18"])
def test_encoders_share_features_and_a_headless_form(name):
    torch.manual_seed(0)
    net = ENCODERS[name](embedding_dim=8, width=4, depth=2).eval()
    x = torch.rand(3, 3, 32, 32)
    embs, features = net.forward_with_features(x)
    assert embs.shape == (3, 8) and features.shape == (3, net.feature_dim)
    assert torch.allclose(embs, net(x)) and torch.allclose(net.head(features), embs)
    headless = ENCODERS[name](embedding_dim=None, width=4, depth=2).eval()
    assert headless.embedding_dim == headless.feature_dim
    assert not any(k.startswith("head.") for k in headless.state_dict())
    out, feats = headless.forward_with_features(x)
    assert out.shape == (3, headless.feature_dim) and torch.equal(out, feats)


@pytest.mark.parametrize("name", TRAINED)
def test_a_tiny_run_of_every_algorithm_gives_a_reward_train_rl_accepts(
    name, tiny_dataset, tmp_path, one_thread
):
    run = trained_run(tiny_dataset, name, tmp_path / f"runs/pretrain/{name}-holdout-gripper")
    reward = load_reward(run)
    frames = np.random.default_rng(0).integers(0, 255, (5, 24, 24, 3), dtype=np.uint8)
    values = reward(frames)
    assert values.shape == (5,) and values.dtype == np.float32 and np.isfinite(values).all()
    assert reward.render_size == 24
    layer = reward_layer(name, "gripper", run)
    assert layer == {"reward": "learned", "reward_run": str(run)}


@pytest.mark.parametrize("name", NAMES)
def test_one_construction_path_and_one_set_of_defaults(name):
    """Every algorithm takes exactly its loss_config's fields, keyword-only and without
    defaults of its own (the config's are the only ones), then ``generator``; and the
    factory builds each the one way, from the validated settings."""
    import inspect

    cls = ALGORITHMS[name]
    params = dict(inspect.signature(cls.__init__).parameters)
    params.pop("self")
    generator = params.pop("generator")
    assert generator.kind is inspect.Parameter.KEYWORD_ONLY and generator.default is None
    assert list(params) == list(cls.loss_config.model_fields), name
    for param in params.values():
        assert param.kind is inspect.Parameter.KEYWORD_ONLY, (name, param)
        assert param.default is inspect.Parameter.empty, (name, param)
    config = resolve_layers(PretrainConfig, pretrain_preset("cpu", name))
    assert isinstance(build_algorithm(config), cls)
