"""ImageNet baseline: a run of zero iterations whose model is the checkpoint's backbone,
512-d features without a head, from a local torchvision-layout file (made here, with
random values: nothing is downloaded); without one, one error line and no run."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_algo_registry import algo_config
from test_resnet import fake_checkpoint
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.errors import RunError
from xirl_core.pretrain import pretrain
from xirl_core.reward import embed_goal, load_reward
from xirl_core.rl.reward_choice import reward_layer


def imagenet_like(seed: int) -> dict[str, torch.Tensor]:
    """torchvision's resnet18 keys and shapes (``fake_checkpoint``) with values scaled as
    trained weights are (He-scaled convs, BatchNorm near identity), so 512-d features of
    real frames stay finite through the 20 layers."""
    state = fake_checkpoint(seed=seed)
    for key, value in state.items():
        if value.ndim == 4:
            state[key] = value * (2.0 / value[0].numel()) ** 0.5
        elif key.endswith(("bn1.weight", "bn2.weight", "downsample.1.weight")):
            state[key] = 1.0 + 0.1 * value
        elif key.endswith(("bias", "running_mean")) and not key.startswith("fc."):
            state[key] = 0.1 * value
    return state


@pytest.fixture
def hub(tmp_path, monkeypatch):
    """A torch hub cache holding a torchvision-layout resnet18 checkpoint."""
    folder = tmp_path / "hub"
    (folder / "checkpoints").mkdir(parents=True)
    torch.save(imagenet_like(seed=3), folder / "checkpoints" / "resnet18-f37072fd.pth")
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(folder))
    return folder


def test_the_run_holds_the_checkpoints_backbone_and_embeds_512_d(
    hub, tiny_dataset, tmp_path, one_thread
):
    run = pretrain(algo_config(tiny_dataset, "imagenet"), tmp_path / "run")
    state = encoder_runs.load_checkpoint(run)
    assert state["iteration"] == 0 and not any(k.startswith("head.") for k in state["model"])
    saved = imagenet_like(seed=3)
    for key, value in state["model"].items():
        if not key.endswith("num_batches_tracked"):
            assert torch.equal(value, saved[key]), key
    meta = json.loads((run / "metadata.json").read_text())
    assert meta["algo"] == "imagenet" and meta["init_weights"].startswith("imagenet (")
    records = rf.read_metrics(run)
    assert [r["iter"] for r in records] == [0]
    assert "valid/tau_cross/gripper" in records[0] and "valid/loss" not in records[0]
    embedder = encoder_runs.load_embedder(run)
    assert embedder.embedding_dim == 512
    features = embedder.embed(np.zeros((2, 24, 24, 3), np.uint8))
    assert features.shape == (2, 512) and bool(torch.isfinite(features).all())
    info = embed_goal(run)
    assert info["kind"] == "goal_distance" and info["embedding_dim"] == 512
    reward = load_reward(run)
    values = reward(np.full((3, 24, 24, 3), 90, np.uint8))
    assert values.shape == (3,) and np.isfinite(values).all() and (values <= 0).all()
    assert reward_layer("imagenet", "gripper", run)["reward_run"] == str(run)


def test_an_explicit_weights_file_is_used(tiny_dataset, tmp_path, monkeypatch, one_thread):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "empty-hub"))
    weights = tmp_path / "mine.pth"
    torch.save(fake_checkpoint(seed=5), weights)
    config = algo_config(tiny_dataset, "imagenet", {"model": {"weights": str(weights)}})
    run = pretrain(config, tmp_path / "run")
    conv = encoder_runs.load_checkpoint(run)["model"]["conv1.weight"]
    assert torch.equal(conv, fake_checkpoint(seed=5)["conv1.weight"])


def test_no_checkpoint_stops_before_anything_is_written(tiny_dataset, tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "empty-hub"))
    with pytest.raises(RunError, match="put torchvision's resnet18-.*pth in .*empty-hub"):
        pretrain(algo_config(tiny_dataset, "imagenet"), tmp_path / "run")
    assert not (tmp_path / "run").exists()
    out = tmp_path / "cli"
    result = CliRunner().invoke(
        app, ["pretrain", "--algo", "imagenet", "--data", str(tiny_dataset), "--out", str(out)]
    )
    assert result.exit_code == 1
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "nothing is downloaded" in errors[0] and "empty-hub" in errors[0]
    assert not out.exists()


def test_it_does_not_train(tiny_dataset):
    with pytest.raises(ValueError, match="does not train: max_iters must be 0"):
        algo_config(tiny_dataset, "imagenet", sets=("train.max_iters=5",))
