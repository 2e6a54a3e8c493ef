"""embed_goal and load_reward: files, values, shapes, and the refusals' messages."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)

from xirl_core import encoder_runs
from xirl_core import load_reward as lazily_exported
from xirl_core.data import list_videos
from xirl_core.errors import FramesError, RewardError
from xirl_core.pretrain import checkpoints as ckpt
from xirl_core.pretrain import write_untrained_run
from xirl_core.reward import (
    GOAL_FILE,
    REWARD_FILE,
    embed_goal,
    embed_video,
    load_reward,
)


@pytest.fixture(scope="module")
def run(tiny_dataset, tmp_path_factory):
    folder = write_untrained_run(tiny_config(tiny_dataset), tmp_path_factory.mktemp("r") / "run")
    embed_goal(folder)
    return folder


def test_goal_files_and_their_values(run, tiny_dataset):
    info = json.loads((run / REWARD_FILE).read_text())
    goal = np.load(run / GOAL_FILE)
    assert goal.shape == (8,) and goal.dtype == np.float32
    records = list_videos(tiny_dataset, "train")
    assert info["num_videos"] == len(records) == 8
    embedder = encoder_runs.load_embedder(run)
    lasts = np.stack([r.load_frames()[-1] for r in records])
    firsts = np.stack([r.load_frames()[0] for r in records])
    expected_goal = embedder.embed(lasts).mean(0)
    assert np.allclose(goal, expected_goal.numpy(), atol=1e-6)
    mean_first = (embedder.embed(firsts) - expected_goal).norm(dim=-1).mean().item()
    assert info["distance_scale"] == pytest.approx(1 / mean_first, rel=1e-5)
    assert info["distance"] == "l2" and info["image_size"] == 16
    assert info["render_size"] == 24  # no dataset.json: the frames' size
    assert (
        info["checkpoint"] == "checkpoints/iter_0000000.pt" and len(info["checkpoint_sha256"]) == 64
    )


def test_reward_values_shape_sign_and_any_frame_size(run, tiny_dataset):
    reward = load_reward(run)
    assert lazily_exported is load_reward
    assert reward.render_size == 24 and reward.image_size == 16
    frames = list_videos(tiny_dataset, "valid")[0].load_frames()
    r = reward(frames)
    assert r.shape == (len(frames),) and r.dtype == np.float32 and (r <= 0).all()
    big = np.stack([np.kron(f, np.ones((2, 2, 1), np.uint8)) for f in frames])  # 48 px
    assert reward(big).shape == r.shape
    goal = torch.from_numpy(np.load(run / GOAL_FILE))
    emb = torch.from_numpy(embed_video(run, frames))
    assert np.array_equal(embed_video(reward, frames), emb.numpy())
    manual = -reward.distance_scale * (emb - goal).norm(dim=-1)
    assert np.allclose(r, manual.numpy(), atol=1e-5)
    with pytest.raises(FramesError, match="add a batch axis"):
        reward(frames[0])


def test_squared_distance_option(run, tmp_path):
    import shutil

    copy = tmp_path / "sq"
    shutil.copytree(run, copy)
    info = embed_goal(copy, distance="squared")
    reward = load_reward(copy)
    frames = np.zeros((3, 24, 24, 3), np.uint8)
    emb = torch.from_numpy(embed_video(copy, frames))
    goal = torch.from_numpy(np.load(copy / GOAL_FILE))
    expected = -info["distance_scale"] * ((emb - goal) ** 2).sum(-1)
    assert reward.distance == "squared" and np.allclose(reward(frames), expected.numpy(), atol=1e-5)


def test_reads_the_render_size_from_the_manifest(run, tiny_dataset, tmp_path):
    import shutil

    data = tmp_path / "data"
    shutil.copytree(tiny_dataset, data)
    (data / "dataset.json").write_text(json.dumps({"settings": {"image_size": 384}}))
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    assert embed_goal(copy, data_root=data)["render_size"] == 384


def test_refuses_a_run_without_a_goal(tiny_dataset, tmp_path):
    folder = write_untrained_run(tiny_config(tiny_dataset), tmp_path / "bare")
    with pytest.raises(RewardError, match=f"embed its goal first with `xirl embed-goal {folder}`"):
        load_reward(folder)


def test_a_missing_run_is_named_missing(tmp_path):
    with pytest.raises(RewardError, match=f"no pretraining run at {tmp_path / 'gone'} "):
        load_reward(tmp_path / "gone")


def test_refuses_a_checkpoint_changed_since_the_goal(run, tmp_path):
    import shutil

    copy = tmp_path / "changed"
    shutil.copytree(run, copy)
    state = encoder_runs.load_checkpoint(copy)
    state["iteration"] = 1
    ckpt.save_checkpoint(copy, state)
    with pytest.raises(RewardError, match=r"not the one .* was embedded with .*`xirl embed-goal"):
        load_reward(copy)


def test_a_junk_goal_file_is_named_without_numpys_unsafe_hint(run, tmp_path):
    import shutil

    copy = tmp_path / "junk"
    shutil.copytree(run, copy)
    (copy / GOAL_FILE).write_bytes(b"not an array")
    with pytest.raises(RewardError) as refused:
        load_reward(copy)
    message = str(refused.value)
    assert f"{copy / GOAL_FILE} is not a plain numpy array" in message
    assert "pickle" not in message and "redo it with `xirl embed-goal" in message


def test_reward_kinds_registry_and_a_version_1_reward_file(run, tmp_path):
    """reward.json files written before reward kinds (version 1, no "kind") are
    distance-to-goal rewards and still load; an unknown kind is refused by name."""
    import shutil

    from xirl_core.reward import REWARD_KINDS, GoalDistanceReward, GoalProbabilityReward

    assert set(REWARD_KINDS) == {"goal_distance", "goal_probability"}
    info = json.loads((run / REWARD_FILE).read_text())
    assert info["kind"] == "goal_distance" and info["version"] == 2
    copy = tmp_path / "v1"
    shutil.copytree(run, copy)
    old = {k: v for k, v in info.items() if k != "kind"} | {"version": 1}
    (copy / REWARD_FILE).write_text(json.dumps(old))
    reward = load_reward(copy)
    assert (
        isinstance(reward, GoalDistanceReward) and reward.distance_scale == info["distance_scale"]
    )
    frames = np.zeros((2, 24, 24, 3), np.uint8)
    assert np.array_equal(reward(frames), load_reward(run)(frames))
    (copy / REWARD_FILE).write_text(json.dumps(info | {"kind": "progress"}))
    with pytest.raises(RewardError, match="unknown reward kind 'progress'.*goal_probability"):
        load_reward(copy)
    with pytest.raises(RewardError, match="needs an encoder with one output"):
        GoalProbabilityReward(encoder_runs.load_embedder(run))
