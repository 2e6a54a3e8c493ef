"""``train_sac`` end to end: a short run per reward kind writes the run folder; a second
call resumes from the checkpoint without repeating or losing metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from conftest import tiny_rl_config
from test_rl_fakes import PositionRedReward

from xirl_core.config.rl import RLConfig
from xirl_core.errors import XirlError
from xirl_core.models.precision import resolve_precision
from xirl_core.rl import REWARDS, train_sac
from xirl_core.rl.checkpoint import load_checkpoint
from xirl_core.run_folder import read_metrics


@pytest.mark.parametrize("kind", sorted(REWARDS))
def test_smoke_every_reward_kind_writes_the_run_folder(tmp_path, kind):
    model = PositionRedReward(render_size=16) if kind.startswith("learned") else None
    logged = []
    out = train_sac(
        tiny_rl_config(reward=kind), tmp_path / "run", reward_model=model, on_log=logged.append
    )
    assert {p.name for p in out.iterdir()} == {
        "config.yaml",
        "metadata.json",
        "metrics.jsonl",
        "checkpoints",
        "videos",  # eval_videos (default 2) per evaluation
    }
    assert RLConfig.load_yaml(out / "config.yaml") == tiny_rl_config(reward=kind)
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["finished"] is True and meta["env_steps"] == 300 and meta["obs_dim"] == 48
    assert meta["precision"] == resolve_precision("auto", torch.device("cpu"))  # resolved
    records = read_metrics(out)
    assert records == logged
    train = [r for r in records if "train/updates" in r]
    evals = [r for r in records if "eval/success" in r]
    assert [r["step"] for r in train] == [100, 200, 300]
    assert [r["step"] for r in evals] == [200, 300]  # every 200, and a final one
    last = train[-1]
    assert last["train/updates"] == 300 - 100  # one per transition after the seed steps
    for name in ("train/critic_loss", "train/actor_loss", "train/alpha", "train/episode_return"):
        assert np.isfinite(last[name]), name
    assert all(0.0 <= r["eval/success"] <= 1.0 and r["eval/length"] == 25 for r in evals)
    assert all(r["wall_time"] >= 0 for r in records)
    ckpt = torch.load(out / "checkpoints" / "latest.pt", weights_only=True)
    assert ckpt["progress"]["env_steps"] == 300
    if model is not None:
        assert sum(len(c) for c in model.calls) == 300


def test_resume_continues_the_step_count_without_duplicating_metrics(tmp_path):
    out = tmp_path / "run"
    train_sac(tiny_rl_config(steps=200, reward="debris_height"), out)
    first = read_metrics(out)
    # A crash after a line was written but before its checkpoint: the line must go.
    with open(out / "metrics.jsonl", "a") as f:
        f.write(json.dumps({"step": 300, "train/updates": -1}) + "\n")
    train_sac(tiny_rl_config(steps=400, reward="debris_height"), out)
    records = read_metrics(out)
    assert records[: len(first)] == first
    train = [r for r in records if "train/updates" in r]
    assert [r["step"] for r in train] == [100, 200, 300, 400]
    assert [r["train/updates"] for r in train] == [0, 100, 200, 300]  # counted on
    evals = [r["step"] for r in records if "eval/success" in r]
    assert evals == [200, 400]
    restored = load_checkpoint(out / "checkpoints")
    state, buffer = restored.state, restored.buffer
    assert state["progress"]["env_steps"] == 400 and buffer.added == buffer.size == 400
    assert state["agent"]["updates"] == 300
    assert len(list((out / "checkpoints").glob("buffer-*"))) == 2  # latest and previous only
    wall = [r["wall_time"] for r in records]
    assert wall == sorted(wall)  # training time adds up over sessions
    # Called again when finished: nothing new is written.
    train_sac(tiny_rl_config(steps=400, reward="debris_height"), out)
    assert read_metrics(out) == records


def test_steps_that_are_no_multiple_of_num_envs_stop_exactly_there(tmp_path):
    out = tmp_path / "run"
    train_sac(tiny_rl_config(steps=103, num_envs=4, seed_steps=48, eval_every=100), out)
    restored = load_checkpoint(out / "checkpoints")
    state, buffer = restored.state, restored.buffer
    assert state["progress"]["env_steps"] == 103 and buffer.added == buffer.size == 103
    assert state["agent"]["updates"] == 103 - 48  # one per kept transition
    records = read_metrics(out)
    assert [r["step"] for r in records if "eval/success" in r] == [100, 103]
    # Resumed with more: on from 103, the last step partial again.
    train_sac(tiny_rl_config(steps=110, num_envs=4, seed_steps=48, eval_every=100), out)
    restored = load_checkpoint(out / "checkpoints")
    state, buffer = restored.state, restored.buffer
    assert state["progress"]["env_steps"] == 110 and buffer.added == 110
    assert json.loads((out / "metadata.json").read_text())["env_steps"] == 110


def test_resume_refuses_other_settings_and_foreign_folders(tmp_path):
    out = tmp_path / "run"
    train_sac(tiny_rl_config(steps=100, reward="env", eval_every=100), out)
    with pytest.raises(XirlError, match=r"other settings \(sac\.lr: 0\.0003 -> 0\.001\)"):
        train_sac(
            tiny_rl_config(
                steps=100,
                reward="env",
                sac={"hidden_sizes": [16, 16], "batch_size": 16, "lr": 1e-3},
            ),
            out,
        )
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(XirlError, match="not empty and holds no config.yaml"):
        train_sac(tiny_rl_config(steps=100), tmp_path / "other")


def test_learned_kind_without_a_model_fails_before_training(tmp_path):
    with pytest.raises(XirlError, match="needs a reward model: pass reward_model= or set"):
        train_sac(tiny_rl_config(reward="learned"), tmp_path / "run")


def test_same_seed_same_run(tmp_path):
    a = read_metrics(train_sac(tiny_rl_config(steps=200, reward="env"), tmp_path / "a"))
    b = read_metrics(train_sac(tiny_rl_config(steps=200, reward="env"), tmp_path / "b"))
    strip = [{k: v for k, v in r.items() if k != "wall_time"} for r in a]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time"} for r in b]


def test_a_run_leaves_the_callers_random_state_and_threads_as_they_were(tmp_path):
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    threads = torch.get_num_threads()
    train_sac(tiny_rl_config(reward="debris_height", steps=120, torch_threads=1), tmp_path / "r")
    assert torch.equal(torch.rand(3), expected)
    assert torch.get_num_threads() == threads
