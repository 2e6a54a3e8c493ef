"""``xirl pretrain`` on frames that do not decode: one error line naming the file, a new
run's folder never made (so the corrected command runs in it), a resumed run's files
untouched, and no frame-cache entry for the bad video."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from conftest import make_dataset, tiny_pretrain_args
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import encoder_runs
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.errors import DatasetError
from xirl_core.io import is_temp_name
from xirl_core.pretrain import pretrain

TINY = tiny_pretrain_args(32, "model.encoder=small_cnn", "train.eval_videos=2")


def run(*args: str):
    return CliRunner().invoke(app, ["pretrain", *args])


def errors_of(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("error:")]


def corrupt(frame: Path) -> bytes:
    """Overwrite ``frame`` with bytes no image decoder reads; returns the good bytes."""
    good = frame.read_bytes()
    frame.write_bytes(b"not a png at all \x00\x01\x02")
    return good


def cached_names(root: Path, split: str, embodiment: str) -> list[str]:
    """The names in the frame cache (``{root}/.cache/{key}/{split}/{embodiment}``)."""
    return sorted(p.name for p in (root / ".cache").glob(f"*/{split}/{embodiment}/*"))


@pytest.fixture(autouse=True)
def _restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


@pytest.fixture
def data(tmp_path) -> Path:
    """A dataset of its own (the tests corrupt it): 4 train + 2 valid videos of each of
    gripper and longstick."""
    return make_dataset(tmp_path / "data")


@pytest.mark.parametrize("split", ["train", "valid"])
def test_a_corrupt_frame_of_a_new_run_leaves_no_folder_and_no_cache_entry(data, tmp_path, split):
    video = "2" if split == "train" else "5"  # decoded after longstick's earlier videos
    bad = data / split / "longstick" / video / "3.png"
    good = corrupt(bad)
    out = tmp_path / "run"
    result = run("--data", str(data), "--out", str(out), "--max-iters", "2", *TINY)
    assert result.exit_code == 1, result.output
    errors = errors_of(result)
    assert len(errors) == 1 and str(bad) in errors[0], result.stderr
    assert "Traceback" not in result.output
    assert not out.exists()
    # Videos decoded before the bad one are cached; the bad one has no entry, whole or half.
    names = cached_names(data, split, "longstick")
    before = ["0", "1"] if split == "train" else ["4"]
    assert sorted(n.split("-")[0] for n in names) == before
    assert not any(is_temp_name(p.name) for p in (data / ".cache").rglob("*"))
    # The corrected dataset runs in the same folder, no --resume needed.
    bad.write_bytes(good)
    fixed = run("--data", str(data), "--out", str(out), "--max-iters", "2", *TINY)
    assert fixed.exit_code == 0, fixed.output
    assert encoder_runs.load_checkpoint(out)["iteration"] == 2
    assert any(n.startswith(f"{video}-") for n in cached_names(data, split, "longstick"))


def test_a_corrupt_frame_leaves_a_resumed_run_as_it_was(data, tmp_path):
    out = tmp_path / "run"
    first = run("--data", str(data), "--out", str(out), "--max-iters", "2", *TINY)
    assert first.exit_code == 0, first.output
    files = sorted(p for p in out.rglob("*") if p.is_file())
    assert out / "config.yaml" in files and encoder_runs.latest_checkpoint(out) in files
    before = {p: p.read_bytes() for p in files}
    bad = data / "train" / "gripper" / "1" / "0.png"
    good = corrupt(bad)
    more = run("--resume", "--out", str(out), "--max-iters", "4")
    assert more.exit_code == 1, more.output
    errors = errors_of(more)
    assert len(errors) == 1 and str(bad) in errors[0], more.stderr
    # config.yaml (max_iters still 2), checkpoint, metadata and metrics: byte for byte.
    assert sorted(p for p in out.rglob("*") if p.is_file()) == files
    assert {p: p.read_bytes() for p in files} == before
    assert PretrainConfig.load_yaml(out / "config.yaml").train.max_iters == 2
    bad.write_bytes(good)
    again = run("--resume", "--out", str(out), "--max-iters", "4")
    assert again.exit_code == 0, again.output
    assert encoder_runs.load_checkpoint(out)["iteration"] == 4


def test_an_existing_empty_folder_is_left_empty(data, tmp_path):
    """A folder the caller made is theirs: a bad frame leaves it there, as it was."""
    from xirl_cli.commands.pretrain import resolve_config

    corrupt(data / "valid" / "gripper" / "4" / "2.png")
    config = resolve_config("cpu", None, {"data": {"root": str(data)}}, TINY[1::2], None)
    out = tmp_path / "mine"
    out.mkdir()
    started = []
    with pytest.raises(DatasetError, match=r"valid/gripper/4/2\.png"):
        pretrain(config, out, on_start=lambda: started.append(True))
    assert started == [True]  # announced once the cheap checks passed, before decoding
    assert out.is_dir() and list(out.iterdir()) == []
