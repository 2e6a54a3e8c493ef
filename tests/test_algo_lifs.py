"""LIFS: invariance and reconstruction on hand-made inputs, the decoders (the reference's
U-Net on every encoder's stage maps, and the pooled one of older runs), a step that
lowers the loss, and a run: the decoder is trained and checkpointed, resuming is exact,
a run folder written before the U-Net resumes with its pooled decoder, and early
stopping keeps the best weights as the run's model."""

from __future__ import annotations

import json
import typing

import pytest
import torch
import torch.nn.functional as F
import yaml
from test_algo_registry import (
    algo_config,
    fixed_batch,
    seeded_algo_and_encoder,
    steps_lower_the_loss,
)

from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.algos.base import VideoBatch
from xirl_core.algos.lifs import DECODERS, LIFS, FeatureDecoder, UNetDecoder
from xirl_core.config.base import flatten
from xirl_core.config.layers import resolve_layers
from xirl_core.config.losses import LIFSLossConfig
from xirl_core.config.pretrain import RESUMABLE_FIELDS, PretrainConfig, pretrain_preset
from xirl_core.encoder_runs import build_encoder
from xirl_core.errors import RunError, XirlError
from xirl_core.losses.lifs import invariance_loss, lifs_loss
from xirl_core.models.encoders import ENCODERS
from xirl_core.models.precision import FastEncoder
from xirl_core.pretrain import pretrain
from xirl_core.pretrain.factory import build_algorithm
from xirl_core.reward import embed_goal, load_reward


def lifs(**changes) -> LIFS:
    """LIFS with LIFSLossConfig's defaults (the one set) and ``changes``."""
    return LIFS(**LIFSLossConfig(**changes).model_dump())


def first_stage_weight(encoder: torch.nn.Module) -> torch.Tensor:
    """A parameter of the encoder's first stage (small CNN: block 1; ResNet: layer1)."""
    return (
        encoder.layer1[0].conv1.weight if hasattr(encoder, "layer1") else encoder.features[0].weight
    )


def test_invariance_of_hand_made_embeddings():
    """B = 3 videos, T = 2, D = 1. t = 0: values 0, 1, 3 -> pair distances^2 1, 9, 4;
    t = 1: 2, 2, 2 -> 0. Mean over 2 x 3 (t, pair) = 14 / 6; / temperature 0.5."""
    embs = torch.tensor([[[0.0], [2.0]], [[1.0], [2.0]], [[3.0], [2.0]]])
    assert invariance_loss(embs, 0.5).item() == pytest.approx(14 / 6 / 0.5)
    assert invariance_loss(torch.ones(4, 3, 2), 0.1).item() == 0.0
    with pytest.raises(XirlError, match="B >= 2"):
        invariance_loss(torch.zeros(1, 3, 2), 0.1)


def test_total_is_invariance_plus_weighted_reconstruction():
    embs = torch.tensor([[[0.0, 0.0]], [[0.3, 0.4]]])  # distance^2 0.25 -> 2.5 at 0.1
    recon = torch.full((2, 3, 4, 4), 0.5)
    target = torch.zeros(2, 3, 4, 4)  # MSE 0.25
    total = lifs_loss(embs, recon, target, temperature=0.1, reconstruction_weight=2.0)
    assert total.item() == pytest.approx(2.5 + 2 * 0.25)
    with pytest.raises(XirlError, match="differ in shape"):
        lifs_loss(embs, recon, target[:, :, :2], temperature=0.1, reconstruction_weight=1.0)


@pytest.mark.parametrize("size", [28, 30])
def test_decoder_makes_frames_of_the_target_size(size):
    decoder = FeatureDecoder(feature_dim=16, size=size, width=4)
    with torch.no_grad():
        out = decoder(torch.randn(5, 16))
    assert out.shape == (5, 3, size, size)
    assert float(out.min()) >= 0.0 and float(out.max()) <= 1.0


@pytest.mark.parametrize("name", ["small_cnn", "resnet18"])
@pytest.mark.parametrize("px", [32, 64])
def test_the_unet_makes_28_px_frames_from_every_encoders_stage_maps(name, px, one_thread):
    torch.manual_seed(0)
    encoder = ENCODERS[name](embedding_dim=8, width=4, depth=4)
    decoder = UNetDecoder.for_encoder(encoder, 28, 8)
    assert decoder.stage_channels == encoder.stage_channels == (4, 8, 16, 32)
    x = torch.rand(5, 3, px, px)
    embs, maps = encoder.forward_with_feature_maps(x)
    assert [m.shape[1] for m in maps] == list(encoder.stage_channels)
    assert [m.shape[-1] for m in maps] == sorted((m.shape[-1] for m in maps), reverse=True)
    with torch.no_grad():
        out = decoder(maps)
    assert out.shape == (5, 3, 28, 28)
    assert float(out.min()) >= 0.0 and float(out.max()) <= 1.0
    encoder.eval()  # the same pass as forward and forward_with_features, to the bit
    embs, maps = encoder.forward_with_feature_maps(x)
    pooled_embs, pooled = encoder.forward_with_features(x)
    assert torch.equal(embs, encoder(x)) and torch.equal(embs, pooled_embs)
    assert torch.equal(maps[-1].mean(dim=(-2, -1)), pooled)
    with pytest.raises(ValueError, match="expected 4 stage maps, got 3"):
        decoder(maps[1:])


@pytest.mark.parametrize("name", ["small_cnn", "resnet18"])
def test_the_fast_encoder_hands_the_unet_bf16_channels_last_maps(name, one_thread):
    torch.manual_seed(0)
    encoder = ENCODERS[name](embedding_dim=8, width=4, depth=3).eval()
    x = torch.rand(2, 3, 32, 32)
    with torch.no_grad():
        _, plain = encoder.forward_with_feature_maps(x)
        fast = FastEncoder(encoder, "bf16", channels_last=True)
        assert fast.stage_channels == encoder.stage_channels
        embs, maps = fast.forward_with_feature_maps(x)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = UNetDecoder.for_encoder(fast, 28, 8)(maps)
    assert embs.dtype == torch.float32 and embs.shape == (2, 8)
    for m, p in zip(maps, plain, strict=True):
        assert m.dtype == torch.bfloat16 and m.shape == p.shape
        assert m.is_contiguous(memory_format=torch.channels_last)
        assert torch.allclose(m.float(), p, rtol=0.1, atol=0.1)  # bf16 rounding only
    assert out.shape == (2, 3, 28, 28)


@pytest.mark.parametrize("name", ["small_cnn", "resnet18"])
def test_the_skips_carry_the_reconstruction_gradient_to_the_first_stage(name, one_thread):
    """With every deeper stage's map cut from the graph, only the skip from stage 1
    connects the reconstruction to the encoder: its first stage still gets a gradient
    and nothing after it does."""
    torch.manual_seed(0)
    encoder = ENCODERS[name](embedding_dim=8, width=4, depth=3)
    decoder = UNetDecoder.for_encoder(encoder, 28, 8)
    _, maps = encoder.forward_with_feature_maps(torch.rand(4, 3, 32, 32))
    out = decoder([maps[0], *(m.detach() for m in maps[1:])])
    F.mse_loss(out, torch.rand(4, 3, 28, 28)).backward()
    assert float(first_stage_weight(encoder).grad.abs().sum()) > 0
    assert encoder.head.weight.grad is None


def test_with_equal_embeddings_the_loss_is_the_unets_reconstruction_alone(one_thread):
    """Two videos of the same frames: their embeddings are equal, so the invariance
    term and its gradient are 0; the loss is the U-Net's MSE against the 28 x 28
    frames, and its gradient reaches the encoder's first stage."""
    torch.manual_seed(0)
    encoder = ENCODERS["small_cnn"](embedding_dim=8, width=4, depth=3)
    algo = lifs(decoder="unet")
    algo.setup(encoder)
    assert algo.feature_maps and isinstance(algo.modules["decoder"], UNetDecoder)
    video = torch.rand(1, 3, 3, 32, 32)
    batch = VideoBatch(
        frames=video.expand(2, -1, -1, -1, -1).contiguous(),
        frame_idxs=torch.tensor([[0, 1, 2], [0, 1, 2]]),
        num_frames=torch.tensor([3, 3]),
    )
    loss = algo.compute_loss(encoder, batch)["loss"]
    with torch.no_grad():
        _, maps = encoder.forward_with_feature_maps(batch.frames.flatten(0, 1))
        target = F.adaptive_avg_pool2d(batch.frames.flatten(0, 1), 28)
        expected = F.mse_loss(algo.modules["decoder"](maps), target)
    assert loss.item() == pytest.approx(expected.item(), rel=1e-6)
    loss.backward()
    assert float(first_stage_weight(encoder).grad.abs().sum()) > 0


def test_the_decoder_setting_and_its_presets():
    """unet in both presets (the reference's decoder); a config without the key means pooled."""
    assert set(typing.get_args(LIFSLossConfig.model_fields["decoder"].annotation)) == set(DECODERS)
    for preset in ("paper", "cpu"):
        config = resolve_layers(PretrainConfig, pretrain_preset(preset, "lifs"))
        assert config.loss.decoder == "unet"
    assert LIFSLossConfig().decoder == "pooled"
    algo = lifs()
    algo.setup(ENCODERS["small_cnn"](width=4, depth=2))
    assert not algo.feature_maps and isinstance(algo.modules["decoder"], FeatureDecoder)


def test_a_training_step_lowers_the_loss(tiny_dataset, one_thread):
    config = algo_config(tiny_dataset, "lifs")
    algo, encoder = seeded_algo_and_encoder(config)
    assert set(algo.modules) == {"decoder"}
    assert isinstance(algo.modules["decoder"], UNetDecoder)
    batch = fixed_batch(tiny_dataset, config)
    for row, n in zip(batch.frame_idxs, batch.num_frames, strict=True):  # strided
        assert row[0] == 0 and row[-1] == n - 1
    decoder_before = [p.clone() for p in algo.modules.parameters()]
    before, after = steps_lower_the_loss(algo, encoder, batch)
    assert after < before
    moved = zip(decoder_before, algo.modules.parameters(), strict=True)
    assert any(not torch.equal(a, b) for a, b in moved)


def test_decoder_is_checkpointed_and_a_resumed_run_is_exact(tiny_dataset, tmp_path, one_thread):
    """With the preset's early stopping on; both runs end at the same iteration with the
    same encoder, decoder and best weights."""
    whole = pretrain(algo_config(tiny_dataset, "lifs"), tmp_path / "whole")
    part = pretrain(algo_config(tiny_dataset, "lifs", {"train": {"max_iters": 3}}), tmp_path / "p")
    pretrain(algo_config(tiny_dataset, "lifs"), part)
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(part)
    assert a["iteration"] == b["iteration"]
    for key in ("model", "algo_modules"):
        assert set(a[key]) == set(b[key]) and all(
            torch.equal(v, b[key][k]) for k, v in a[key].items()
        )
    assert any(k.startswith("decoder.blocks.") for k in a["algo_modules"])  # the U-Net
    assert a["early_stopping"] == b["early_stopping"]
    best_a = torch.load(encoder_runs.best_checkpoint(whole), weights_only=True)
    best_b = torch.load(encoder_runs.best_checkpoint(part), weights_only=True)
    assert best_a["iteration"] == best_b["iteration"]
    assert all(torch.equal(v, best_b["model"][k]) for k, v in best_a["model"].items())


def test_the_best_weights_are_the_runs_model(tiny_dataset, tmp_path, one_thread):
    run = pretrain(algo_config(tiny_dataset, "lifs"), tmp_path / "run")
    best = torch.load(encoder_runs.best_checkpoint(run), weights_only=True)
    evals = [r for r in rf.read_metrics(run) if "valid/loss" in r]
    lowest = min(evals, key=lambda r: r["valid/loss"])
    assert best["iteration"] == lowest["iter"]
    assert best["valid_loss"] == pytest.approx(lowest["valid/loss"])
    assert encoder_runs.model_checkpoint(run) == encoder_runs.best_checkpoint(run)
    embedder = encoder_runs.load_embedder(run)
    assert all(torch.equal(v, embedder.encoder.state_dict()[k]) for k, v in best["model"].items())
    info = embed_goal(run)
    assert info["checkpoint"] == "checkpoints/best.pt"
    assert load_reward(run).embedder.embedding_dim == 32
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["model_checkpoint"] == "checkpoints/best.pt" and "stopped_early" in meta


def test_a_run_folder_written_before_the_unet_resumes_with_its_pooled_decoder(
    tiny_dataset, tmp_path, one_thread
):
    """A pooled run cut at iteration 3 whose config.yaml lacks ``decoder`` (as the code
    before the U-Net wrote it) loads as pooled with the fingerprint it had, resumes as
    ``--resume`` does (its config.yaml as the base layer) and ends as an uninterrupted
    pooled run; the presets' unet is refused in that folder."""
    pooled = {"loss": {"decoder": "pooled"}}
    # the preset of that code's time (cut short videos, the small CNN)
    then = {"preset": "cpu-small"}
    whole = pretrain(algo_config(tiny_dataset, "lifs", pooled, **then), tmp_path / "whole")
    old = pretrain(
        algo_config(tiny_dataset, "lifs", pooled, {"train": {"max_iters": 3}}, **then),
        tmp_path / "old",
    )
    path = old / rf.CONFIG_FILE
    saved = yaml.safe_load(path.read_text())
    assert saved["loss"].pop("decoder") == "pooled"
    assert saved["data"].pop("short_videos") == "cut"  # a later setting, absent then too
    path.write_text(yaml.safe_dump(saved, sort_keys=False))

    loaded = PretrainConfig.load_yaml(path)
    assert loaded.loss.decoder == "pooled"
    before = {  # the fingerprint the code before the U-Net computed
        k: v
        for k, v in flatten(saved).items()
        if not any(k == r or k.startswith(f"{r}.") for r in RESUMABLE_FIELDS)
    }
    assert loaded.fingerprint() == before
    algo = build_algorithm(loaded)
    algo.setup(build_encoder(loaded.model))
    assert isinstance(algo.modules["decoder"], FeatureDecoder) and not algo.feature_maps

    with pytest.raises(RunError, match="loss.decoder: \\(unset\\) -> 'unet'"):
        pretrain(algo_config(tiny_dataset, "lifs", **then), old)
    resumed = resolve_layers(PretrainConfig, saved, {"train": {"max_iters": 6}})
    pretrain(resumed, old)
    a, b = encoder_runs.load_checkpoint(whole), encoder_runs.load_checkpoint(old)
    assert a["iteration"] == b["iteration"]
    assert any(k.startswith("decoder.project.") for k in b["algo_modules"])
    for key in ("model", "algo_modules"):
        assert set(a[key]) == set(b[key]) and all(
            torch.equal(v, b[key][k]) for k, v in a[key].items()
        )


def test_the_unet_runs_in_its_maps_precision_and_the_loss_stays_fp32(one_thread):
    """bf16 maps (a bf16 encoder) run the decoder in bf16, fp32 maps in fp32; the
    reconstruction the loss sees is fp32 either way, and both agree to bf16 rounding."""
    torch.manual_seed(0)
    encoder = ENCODERS["small_cnn"](embedding_dim=8, width=4, depth=3).eval()
    algo = lifs(temperature=1e6, decoder="unet")  # invariance ~ 0: the reconstruction only
    algo.setup(encoder)
    frames = torch.rand(2, 3, 3, 32, 32)
    batch = VideoBatch(frames, torch.arange(3).repeat(2, 1), torch.tensor([3, 3]))
    seen = []
    algo.modules["decoder"].register_forward_hook(lambda _m, _i, out: seen.append(out.dtype))
    with torch.no_grad():
        fp32 = algo.compute_loss(encoder, batch)["loss"]
        bf16 = algo.compute_loss(FastEncoder(encoder, "bf16", channels_last=True), batch)["loss"]
    assert seen == [torch.float32, torch.bfloat16]
    assert fp32.dtype == bf16.dtype == torch.float32
    assert torch.allclose(fp32, bf16, rtol=0.05)
