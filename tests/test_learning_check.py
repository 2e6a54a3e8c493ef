"""Noticing a pretraining run that learns nothing: the two signs, the trivial loss of
each algorithm, the warning, the metadata and early stopping's best."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from conftest import tiny_pretrain_args
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import encoder_runs
from xirl_core.algos import ALGORITHMS
from xirl_core.algos.base import VideoBatch
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.pretrain import pretrain
from xirl_core.pretrain.factory import build_algorithm
from xirl_core.pretrain.learning_check import (
    MIN_SPREAD,
    LearningCheck,
    embedding_spread,
    not_learning,
)


def test_spread_is_scale_free_and_zero_for_a_collapsed_embedding():
    rng = np.random.default_rng(0)
    videos = [rng.normal(size=(9, 4)) + 3.0 for _ in range(3)]
    spread = embedding_spread(videos)
    assert spread > 0.1
    assert embedding_spread([v * 1e-6 for v in videos]) == pytest.approx(spread)
    point = rng.normal(size=4)
    collapsed = [np.tile(point, (9, 1)) + rng.normal(size=(9, 4)) * 1e-9 for _ in range(3)]
    assert embedding_spread(collapsed) < MIN_SPREAD
    assert embedding_spread([np.zeros((5, 4))]) == 0.0


def test_either_sign_says_not_learning_and_names_itself():
    assert (
        not_learning({"valid/loss": 0.05, "valid/trivial_loss": 0.083, "valid/spread": 0.4}) is None
    )
    stuck = not_learning({"valid/loss": 0.081, "valid/trivial_loss": 0.083})
    assert "valid/loss 0.081 is within 5% of 0.083" in stuck
    flat = not_learning({"valid/loss": 0.01, "valid/trivial_loss": 0.083, "valid/spread": 1e-9})
    assert "barely move" in flat and "valid/loss" not in flat
    assert not_learning({"valid/loss": 0.5}) is None  # nothing to compare with


def uniform_batch(b=3, t=5, lengths=(7, 9, 12)) -> VideoBatch:
    idxs = torch.stack([torch.linspace(0, n - 1, t).round().long() for n in lengths[:b]])
    return VideoBatch(
        frames=torch.zeros(b, t, 3, 8, 8),
        frame_idxs=idxs,
        num_frames=torch.tensor(lengths[:b]),
    )


def test_tccs_trivial_loss_is_uniform_matching():
    """A constant embedding matches every frame uniformly: each cycle predicts the mean
    time of its video, so the loss is the mean variance of the videos' times."""
    batch = uniform_batch()
    config = PretrainConfig.model_validate(pretrain_preset("cpu"))
    trivial = build_algorithm(config).trivial_loss(batch, 32)
    steps = batch.frame_idxs.double() / batch.num_frames.double().unsqueeze(1)
    expected = steps.var(dim=1, unbiased=False).mean()
    assert trivial.item() == pytest.approx(expected.item(), rel=1e-5)


@pytest.mark.parametrize("algo", [a for a in ALGORITHMS if ALGORITHMS[a].trains])
def test_every_training_algorithm_has_a_finite_trivial_loss_or_none(algo):
    config = PretrainConfig.model_validate(pretrain_preset("cpu", algo))
    algorithm = build_algorithm(config)
    b = uniform_batch()
    batch = (
        VideoBatch(b.frames, b.frame_idxs, b.num_frames, b.frames) if algorithm.second_view else b
    )
    trivial = algorithm.trivial_loss(batch, config.model.embedding_dim or 8)
    if algorithm.uses_features:
        assert trivial is None
    else:
        assert torch.isfinite(trivial) and trivial.item() > 0.0


def test_the_check_warns_once_per_turn_and_only_after_the_warm_up():
    check = LearningCheck(after=10)
    assert check.update("stuck", 5) is None and check.metadata() is None
    assert "not learning at iteration 10: stuck" in check.update("stuck", 10)
    assert check.update("stuck", 15) is None  # still so: no second line
    assert check.update(None, 20) is None
    assert check.metadata() == {
        "iteration": 20, "learning": True, "reason": None, "first_not_learning": 10,
    }  # fmt: skip
    assert "iteration 25" in check.update("again", 25)
    assert LearningCheck(after=None).update("stuck", 100) is None


# valid/loss by iteration against a trivial loss of 1: not learning until 9, then less.
SCRIPTED = {0: 1.0, 3: 0.97, 6: 0.96, 9: 0.5, 12: 0.6, 15: 0.55, 18: 0.4}


@pytest.fixture
def scripted(monkeypatch):
    from xirl_core.pretrain.trainer import _Trainer

    monkeypatch.setattr(
        _Trainer,
        "_evaluate",
        lambda self: {"valid/loss": SCRIPTED[self.iteration], "valid/trivial_loss": 1.0},
    )


def test_early_stopping_never_keeps_an_evaluation_that_is_not_learning(
    tiny_dataset, tmp_path, scripted
):
    notes = []
    config = tiny_config(
        tiny_dataset, max_iters=18, early_stopping_patience=2, learning_check_after=3
    )
    run = pretrain(config, tmp_path / "run", on_note=notes.append)
    best = torch.load(encoder_runs.best_checkpoint(run), weights_only=True)
    assert best["iteration"] == 9  # 6 had a lower loss than 3 and 0, but learned nothing
    warnings = [n for n in notes if n.startswith("warning:")]
    assert len(warnings) == 1 and "not learning at iteration 3" in warnings[0]
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["learning_check"] == {
        "iteration": 15, "learning": True, "reason": None, "first_not_learning": 3,
    }  # fmt: skip


def test_a_resumed_run_keeps_the_verdict_and_does_not_warn_again(tiny_dataset, tmp_path, scripted):
    part = tiny_config(tiny_dataset, max_iters=6, learning_check_after=3)
    notes = []
    run = pretrain(part, tmp_path / "run", on_note=notes.append)
    assert sum(n.startswith("warning:") for n in notes) == 1
    notes.clear()
    pretrain(
        tiny_config(tiny_dataset, max_iters=9, learning_check_after=3), run, on_note=notes.append
    )
    assert not any(n.startswith("warning:") for n in notes)
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["learning_check"]["first_not_learning"] == 3
    assert meta["learning_check"]["learning"] is True  # 9 learned


def test_the_command_warns_and_its_summary_says_so(tiny_dataset, tmp_path):
    """A temperature so high that every soft match is uniform: the run cannot learn."""
    out = tmp_path / "stuck"
    args = tiny_pretrain_args(16, "loss.temperature=1e9", "train.learning_check_after=2")
    result = CliRunner().invoke(
        app,
        ["pretrain", "--data", str(tiny_dataset), "--holdout", "gripper", "--max-iters", "4",
         "--out", str(out), *args],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    warned = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert len(warned) == 1 and "not learning at iteration 2" in warned[0]
    summary = [line for line in result.stdout.splitlines() if line.startswith("warning:")]
    assert len(summary) == 1 and "not learning at iteration 4" in summary[0]
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["learning_check"]["learning"] is False
    assert "within 5%" in meta["learning_check"]["reason"]
