"""Goal classifier: the BCE on hand-made logits, a step that lowers it, and its reward
(goal probabilities in [0, 1], no goal embedding) through embed-goal, load_reward and a
short SAC run (the reference's goal-classifier buffer could not run; docs/design/rl.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from test_algo_registry import (
    algo_config,
    fixed_batch,
    seeded_algo_and_encoder,
    steps_lower_the_loss,
    trained_run,
)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.errors import RewardError, XirlError
from xirl_core.losses.goal_classifier import goal_classifier_loss, goal_labels
from xirl_core.reward import GOAL_FILE, REWARD_FILE, embed_goal, embed_video, load_reward
from xirl_core.rl.reward_choice import reward_layer


def softplus(x: float) -> float:
    return math.log1p(math.exp(x))


def test_loss_of_hand_made_logits():
    """BCE(x, 1) = softplus(-x), BCE(x, 0) = softplus(x); the goal is index 0."""
    assert goal_labels(2, 3).tolist() == [[1, 0, 0], [1, 0, 0]]
    assert goal_classifier_loss(torch.zeros(2, 5, 1)).item() == pytest.approx(math.log(2))
    logits = torch.tensor([[2.0, -1.0, 0.5]])
    expected = (softplus(-2.0) + softplus(-1.0) + softplus(0.5)) / 3
    assert goal_classifier_loss(logits).item() == pytest.approx(expected, rel=1e-6)
    right = torch.tensor([[20.0, -20.0, -20.0]])
    assert goal_classifier_loss(right).item() < 1e-8
    with pytest.raises(XirlError, match="one logit per frame"):
        goal_classifier_loss(torch.zeros(2, 3, 4))


def test_a_training_step_lowers_the_loss(tiny_dataset, one_thread):
    config = algo_config(tiny_dataset, "goal-classifier")
    algo, encoder = seeded_algo_and_encoder(config)
    assert encoder.embedding_dim == 1  # the required head: Linear(features, 1)
    batch = fixed_batch(tiny_dataset, config)
    n = batch.num_frames.unsqueeze(-1)
    assert bool((batch.frame_idxs[:, 0] >= n[:, 0] - 5).all())  # goal frames first
    before, after = steps_lower_the_loss(algo, encoder, batch)
    assert after < before


@pytest.fixture(scope="module")
def classifier_run(tiny_dataset, tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("gc") / "runs/pretrain/goal-classifier-holdout-gripper"
    return trained_run(tiny_dataset, "goal-classifier", out, {"data": {"holdout": "gripper"}})


def test_embed_goal_writes_a_goal_probability_reward(classifier_run, tiny_dataset):
    info = json.loads((classifier_run / REWARD_FILE).read_text())
    assert info["kind"] == "goal_probability" and info["version"] == 2
    assert "distance_scale" not in info and not (classifier_run / GOAL_FILE).exists()
    assert info["embedding_dim"] == 1 and info["render_size"] == 24
    assert 0.0 <= info["mean_first_frame_probability"] <= 1.0
    assert 0.0 <= info["mean_last_frame_probability"] <= 1.0
    assert info["embodiments"] == ["longstick"]
    with pytest.raises(RewardError, match="--distance is for distance-to-goal rewards"):
        embed_goal(classifier_run, distance="squared")


def test_reward_is_the_sigmoid_of_the_logit(classifier_run, tiny_dataset):
    from xirl_core.data import list_videos

    reward = load_reward(classifier_run)
    frames = list_videos(tiny_dataset, "valid")[0].load_frames()
    values = reward(frames)
    assert values.shape == (len(frames),) and values.dtype == np.float32
    assert ((values >= 0.0) & (values <= 1.0)).all()
    logits = embed_video(reward, frames)[:, 0]
    assert np.allclose(values, 1 / (1 + np.exp(-logits)), atol=1e-6)
    assert reward_layer("goal-classifier", "gripper", classifier_run)["reward"] == "learned"


def test_embed_goal_command_says_what_it_wrote(classifier_run):
    result = CliRunner().invoke(app, ["embed-goal", str(classifier_run)])
    assert result.exit_code == 0, result.output
    assert "goal probability, mean" in result.stdout and "distance_scale" not in result.stdout
    assert f"wrote {classifier_run / 'reward.json'}" in result.stdout
    bad = CliRunner().invoke(app, ["embed-goal", str(classifier_run), "--distance", "l2"])
    assert bad.exit_code == 1 and "--distance is for distance-to-goal" in bad.stderr


def test_sac_trains_on_the_goal_classifier_reward(classifier_run, tmp_path):
    """The reference's goal-classifier buffer could not run (docs/design/rl.md); ours takes
    it like any learned reward, every transition rewarded with a probability."""
    from conftest import tiny_rl_config

    from xirl_core.rl import train_sac
    from xirl_core.run_folder import read_metrics

    config = tiny_rl_config(reward="learned", reward_run=str(classifier_run), embodiment="gripper")
    out = train_sac(config, tmp_path / "rl")
    records = read_metrics(out)
    train = [r for r in records if "train/updates" in r]
    assert train[-1]["step"] == 300
    returns = [r["train/episode_return"] for r in train if "train/episode_return" in r]
    assert returns and all(0.0 <= x <= 25.0 for x in returns)  # 25 steps of [0, 1] rewards


def test_a_classifier_run_needs_a_one_logit_head(tiny_dataset):
    with pytest.raises(ValueError, match="needs model.embedding_dim 1"):
        algo_config(tiny_dataset, "goal-classifier", {"model": {"embedding_dim": 8}})
