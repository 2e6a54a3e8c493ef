"""LIFS: invariance and reconstruction on hand-made inputs, the decoder, a step that
lowers the loss, and a run: the decoder is trained and checkpointed, resuming is exact,
and early stopping keeps the best weights as the run's model."""

from __future__ import annotations

import json

import pytest
import torch
from test_algo_registry import (
    algo_config,
    fixed_batch,
    seeded_algo_and_encoder,
    steps_lower_the_loss,
)

from xirl_core.algos.lifs import FeatureDecoder
from xirl_core.errors import XirlError
from xirl_core.losses.lifs import invariance_loss, lifs_loss
from xirl_core.reward import embed_goal, load_reward
from xirl_core.train import pretrain
from xirl_core.train import run_folder as rf


def test_invariance_of_hand_made_embeddings():
    """B = 3 videos, T = 2, D = 1. t = 0: values 0, 1, 3 -> pair distances^2 1, 9, 4;
    t = 1: 2, 2, 2 -> 0. Mean over 2 x 3 (t, pair) = 14 / 6; / temperature 0.5."""
    embs = torch.tensor([[[0.0], [2.0]], [[1.0], [2.0]], [[3.0], [2.0]]])
    assert invariance_loss(embs, 0.5).item() == pytest.approx(14 / 6 / 0.5)
    assert invariance_loss(torch.ones(4, 3, 2)).item() == 0.0
    with pytest.raises(XirlError, match="B >= 2"):
        invariance_loss(torch.zeros(1, 3, 2))


def test_total_is_invariance_plus_weighted_reconstruction():
    embs = torch.tensor([[[0.0, 0.0]], [[0.3, 0.4]]])  # distance^2 0.25 -> 2.5 at 0.1
    recon = torch.full((2, 3, 4, 4), 0.5)
    target = torch.zeros(2, 3, 4, 4)  # MSE 0.25
    total = lifs_loss(embs, recon, target, temperature=0.1, reconstruction_weight=2.0)
    assert total.item() == pytest.approx(2.5 + 2 * 0.25)
    with pytest.raises(XirlError, match="differ in shape"):
        lifs_loss(embs, recon, target[:, :, :2])


@pytest.mark.parametrize("size", [28, 30])
def test_decoder_makes_frames_of_the_target_size(size):
    decoder = FeatureDecoder(feature_dim=16, size=size, width=4)
    with torch.no_grad():
        out = decoder(torch.randn(5, 16))
    assert out.shape == (5, 3, size, size)
    assert float(out.min()) >= 0.0 and float(out.max()) <= 1.0


def test_a_training_step_lowers_the_loss(tiny_dataset, one_thread):
    config = algo_config(tiny_dataset, "lifs")
    algo, encoder = seeded_algo_and_encoder(config)
    assert set(algo.modules) == {"decoder"}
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
    a, b = rf.load_checkpoint(whole), rf.load_checkpoint(part)
    assert a["iteration"] == b["iteration"]
    for key in ("model", "algo_modules"):
        assert set(a[key]) == set(b[key]) and all(
            torch.equal(v, b[key][k]) for k, v in a[key].items()
        )
    assert any(k.startswith("decoder.") for k in a["algo_modules"])
    assert a["early_stopping"] == b["early_stopping"]
    best_a = torch.load(rf.best_checkpoint(whole), weights_only=True)
    best_b = torch.load(rf.best_checkpoint(part), weights_only=True)
    assert best_a["iteration"] == best_b["iteration"]
    assert all(torch.equal(v, best_b["model"][k]) for k, v in best_a["model"].items())


def test_the_best_weights_are_the_runs_model(tiny_dataset, tmp_path, one_thread):
    run = pretrain(algo_config(tiny_dataset, "lifs"), tmp_path / "run")
    best = torch.load(rf.best_checkpoint(run), weights_only=True)
    evals = [r for r in rf.read_metrics(run) if "valid/loss" in r]
    lowest = min(evals, key=lambda r: r["valid/loss"])
    assert best["iteration"] == lowest["iter"]
    assert best["valid_loss"] == pytest.approx(lowest["valid/loss"])
    assert rf.model_checkpoint(run) == rf.best_checkpoint(run)
    embedder = rf.load_embedder(run)
    assert all(torch.equal(v, embedder.encoder.state_dict()[k]) for k, v in best["model"].items())
    info = embed_goal(run)
    assert info["checkpoint"] == "checkpoints/best.pt"
    assert load_reward(run).embedder.embedding_dim == 32
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["model_checkpoint"] == "checkpoints/best.pt" and "stopped_early" in meta
