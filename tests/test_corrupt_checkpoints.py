"""A checkpoint that does not load: a resume falls back to the newest that does (and
says so in one line), every reader calls it corrupt, and an RL save that fails to
write leaves the last good pair, with no buffer folder beside it."""

from __future__ import annotations

import builtins
import errno
import shutil

import numpy as np
import pytest
import torch
from conftest import tiny_rl_config as tiny
from test_pretrain import tiny_config
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import encoder_runs
from xirl_core.errors import CorruptCheckpointError
from xirl_core.io import read_jsonl
from xirl_core.pretrain import pretrain
from xirl_core.reward import embed_goal, load_reward
from xirl_core.rl import checkpoint as rl_checkpoint
from xirl_core.rl import train_sac
from xirl_core.rl.buffer import ReplayBuffer


def truncate(path) -> None:
    """Cut a file to half its bytes, as a copy that ran out of space leaves it."""
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def error_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("error:")]


@pytest.fixture(scope="module")
def run3(tiny_dataset, tmp_path_factory):
    """A pretraining run of 3 iterations with checkpoints 2 and 3, and its goal."""
    run = tmp_path_factory.mktemp("ckpt") / "run"
    pretrain(tiny_config(tiny_dataset, max_iters=3, checkpoint_every=2, keep_checkpoints=2), run)
    embed_goal(run)
    return run


@pytest.fixture
def damaged(run3, tmp_path):
    """A copy of ``run3`` whose newest checkpoint (iteration 3) is cut short."""
    copy = tmp_path / "run"
    shutil.copytree(run3, copy)
    truncate(copy / "checkpoints" / "iter_0000003.pt")
    return copy


def test_a_resume_falls_back_to_the_newest_checkpoint_that_loads(damaged, one_thread):
    newest, older = (damaged / "checkpoints" / f"iter_000000{i}.pt" for i in (3, 2))
    result = CliRunner().invoke(
        app, ["pretrain", "--resume", "--out", str(damaged), "--max-iters", "4"]
    )
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if "warning:" in line]
    assert len(warnings) == 1, result.stderr
    assert f"{newest} is corrupt" in warnings[0] and f"resuming from {older}" in warnings[0]
    assert "resuming" in result.stderr and "at iteration 2" in result.stderr
    assert encoder_runs.load_checkpoint(damaged)["iteration"] == 4
    # the corrupt file is gone (iteration 3 is no multiple of checkpoint_every 2)
    assert [p.name for p in encoder_runs.list_checkpoints(damaged)] == [
        "iter_0000002.pt",
        "iter_0000004.pt",
    ]


def test_a_run_whose_every_checkpoint_is_corrupt_is_one_error_line(damaged):
    truncate(damaged / "checkpoints" / "iter_0000002.pt")
    result = CliRunner().invoke(
        app, ["pretrain", "--resume", "--out", str(damaged), "--max-iters", "4"]
    )
    assert result.exit_code == 1, result.output
    (line,) = error_lines(result)
    assert f"every checkpoint of {damaged} is corrupt" in line and "Traceback" not in result.output


def test_every_reader_calls_a_corrupt_checkpoint_corrupt(damaged, tiny_dataset, tmp_path):
    newest = damaged / "checkpoints" / "iter_0000003.pt"
    with pytest.raises(CorruptCheckpointError, match=f"{newest} is corrupt"):
        load_reward(damaged)
    video = tiny_dataset / "train" / "gripper" / "0"
    for args in (
        ["visualize", "reward", str(video), "--run", str(damaged), "-o", str(tmp_path / "r.png")],
        ["embed-goal", str(damaged)],
        ["eval-alignment", str(damaged)],
    ):
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 1, result.output
        (line,) = error_lines(result)
        assert f"checkpoint {newest} is corrupt" in line, line
        assert "sha256" not in line and "`xirl pretrain --resume --out" in line


@pytest.fixture
def rl_run(tmp_path):
    out = tmp_path / "rl"
    train_sac(tiny(steps=200, checkpoint_every=100, reward="debris_height"), out)
    return out


def test_a_failed_rl_save_keeps_the_last_pair_and_no_new_buffer(rl_run, monkeypatch):
    folder = rl_run / "checkpoints"
    before = sorted(p.name for p in folder.iterdir())
    restored = rl_checkpoint.load_checkpoint(folder)
    state, buffer = restored.state, restored.buffer

    real_open = builtins.open

    def no_space_for_a_checkpoint(file, mode="r", *args, **kwargs):
        if "w" in mode and "latest.pt-" in str(file):  # the new checkpoint, staged
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", no_space_for_a_checkpoint)
    with pytest.raises(OSError):
        rl_checkpoint.save_checkpoint(folder, state, buffer, tag=300)
    assert sorted(p.name for p in folder.iterdir()) == before
    assert rl_checkpoint.load_checkpoint(folder).state["progress"] == state["progress"]


def test_a_buffer_folder_left_by_a_killed_save_is_removed_on_resume(rl_run):
    folder = rl_run / "checkpoints"
    stale = folder / "buffer-300-0badc0de"  # written, then killed before latest.pt
    ReplayBuffer(4, 2, 1).save(stale)
    # a finished run, resumed: nothing is trained or saved, the stale folder still goes
    train_sac(tiny(steps=200, checkpoint_every=100, reward="debris_height"), rl_run)
    assert not stale.exists() and len(list(folder.glob("buffer-*"))) == 2  # latest, previous


def test_a_corrupt_newest_rl_checkpoint_falls_back_to_the_previous_one(rl_run):
    folder = rl_run / "checkpoints"
    assert {p.name for p in folder.glob("*.pt")} == {"latest.pt", "previous.pt"}
    assert len(list(folder.glob("buffer-*"))) == 2  # each checkpoint's own buffer
    truncate(folder / "latest.pt")
    result = CliRunner().invoke(
        app, ["train-rl", "--resume", "--out", str(rl_run), "--steps", "300"]
    )
    assert result.exit_code == 0, result.output
    (warning,) = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert f"checkpoint {folder / 'latest.pt'} is corrupt" in warning
    assert "resuming from" in warning and "previous.pt (step 100)" in warning
    # Trained on from step 100 to 300: the log has no gap and no line twice.
    steps = [r["step"] for r in read_jsonl(rl_run / "metrics.jsonl") if "train/episodes" in r]
    assert steps == sorted(set(steps)) and steps[-1] == 300
    assert rl_checkpoint.load_checkpoint(folder).state["progress"]["env_steps"] == 300


def test_every_rl_checkpoint_corrupt_is_one_line_naming_them(rl_run):
    folder = rl_run / "checkpoints"
    truncate(folder / "latest.pt")
    truncate(folder / "previous.pt")
    result = CliRunner().invoke(app, ["train-rl", "--resume", "--out", str(rl_run)])
    assert result.exit_code == 1, result.output
    (line,) = error_lines(result)
    assert f"every checkpoint of {folder} is corrupt" in line
    assert "latest.pt is corrupt" in line and "previous.pt is corrupt" in line


def test_a_corrupt_rl_checkpoint_is_named_corrupt(rl_run):
    folder = rl_run / "checkpoints"
    (folder / "previous.pt").unlink()
    truncate(folder / "latest.pt")
    result = CliRunner().invoke(app, ["train-rl", "--resume", "--out", str(rl_run)])
    assert result.exit_code == 1, result.output
    (line,) = error_lines(result)
    assert f"checkpoint {folder / 'latest.pt'} is corrupt" in line


def test_a_torch_file_that_is_not_a_checkpoint_is_corrupt_too(tmp_path):
    path = tmp_path / "latest.pt"
    torch.save({"weights": torch.zeros(2)}, path)
    with pytest.raises(CorruptCheckpointError, match="names no replay buffer"):
        rl_checkpoint.load_checkpoint(tmp_path)
    np.save(tmp_path / "x.npy", np.zeros(2))  # not torch at all
    (tmp_path / "x.npy").replace(path)
    with pytest.raises(CorruptCheckpointError, match=f"{path} is corrupt") as refused:
        rl_checkpoint.load_checkpoint(tmp_path)
    assert "weights_only" not in str(refused.value)  # torch's unsafe hint is not repeated
