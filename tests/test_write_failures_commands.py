"""Each command, end to end, on a disk that fills up and on a read-only or forbidden
folder: one ``error:`` line and exit 1, what was finished kept readable, and the same
command afterwards finishing the job as if nothing had happened."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest
from conftest import tiny_rl_config
from test_pretrain import tiny_config
from typer.testing import CliRunner
from write_faults import WriteFault, one_error_line

from xirl_cli.main import app
from xirl_core.io import read_jsonl
from xirl_core.pretrain import pretrain
from xirl_core.reward import embed_goal

COLLECT = ["--image-size", "32", "--policy", "random", "--max-steps", "4", "--num-demos", "3"]
REFUSALS = [(errno.EROFS, "Read-only file system"), (errno.EACCES, "Permission denied")]


def invoke(*args) -> object:
    return CliRunner().invoke(app, [str(a) for a in args])


def files(root: Path) -> dict[str, bytes]:
    """Relative path -> bytes of every file under root, but the lock and timing files."""
    skip = {"metadata.json", ".lock"}
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name not in skip and not p.name.startswith(".xirl")
    }


def bytes_written(monkeypatch, root: Path, run) -> int:
    """What ``run()`` writes under ``root`` in all (a fault with room for everything)."""
    with monkeypatch.context() as m:
        fault = WriteFault(root, errno.ENOSPC, budget=10**12).install(m)
        run()
    return fault.used


# -- collect -----------------------------------------------------------------------------
def test_collect_on_a_disk_that_fills_keeps_its_demos_and_resumes(tmp_path, monkeypatch):
    clean, full = tmp_path / "clean", tmp_path / "full"
    args = ["collect", *COLLECT, "--embodiments", "longstick,gripper"]
    total = bytes_written(monkeypatch, clean, lambda: invoke(*args, "--out", clean))
    with monkeypatch.context() as m:
        fault = WriteFault(full, errno.ENOSPC, budget=total // 2).install(m)
        error = one_error_line(invoke(*args, "--out", full))
    assert fault.hits >= 1 and "No space left on device" in error
    assert "free some space and run again" in error
    kept = list(full.rglob("demo.json"))
    assert 0 < len(kept) < 6  # some demos were finished, each one whole
    for demo in kept:
        json.loads(demo.read_text())
    assert not [p for p in full.rglob("*") if p.name.startswith(".xirl-tmp")]
    assert invoke(*args, "--out", full).exit_code == 0  # space again: it completes
    assert files(full) == files(clean)


@pytest.mark.parametrize(("code", "reason"), REFUSALS)
def test_collect_into_a_folder_it_may_not_write_writes_nothing(tmp_path, monkeypatch, code, reason):
    out = tmp_path / "data"
    with monkeypatch.context() as m:
        WriteFault(tmp_path, code).install(m)
        error = one_error_line(invoke("collect", *COLLECT, "--out", out))
    assert reason in error and str(tmp_path) in error
    assert not out.exists() or not list(out.rglob("*"))


# -- pretrain ----------------------------------------------------------------------------
def test_pretrain_on_a_disk_that_fills_keeps_a_checkpoint_and_resumes(
    tiny_dataset, tmp_path, monkeypatch
):
    config = tmp_path / "config.yaml"
    config.write_text(tiny_config(tiny_dataset, max_iters=6).to_yaml())
    clean, full = tmp_path / "clean", tmp_path / "full"
    total = bytes_written(
        monkeypatch, clean, lambda: invoke("pretrain", "--config", config, "--out", clean)
    )
    with monkeypatch.context() as m:
        fault = WriteFault(full, errno.ENOSPC, budget=total * 2 // 3).install(m)
        error = one_error_line(invoke("pretrain", "--config", config, "--out", full))
    assert fault.hits >= 1
    assert "No space left on device" in error or "is the disk full?" in error
    assert list((full / "checkpoints").glob("*.pt"))  # the last good one is kept
    result = invoke("pretrain", "--resume", "--out", full)
    assert result.exit_code == 0, result.output
    last = [r for r in read_jsonl(clean / "metrics.jsonl") if "valid/loss" in r][-1]
    again = [r for r in read_jsonl(full / "metrics.jsonl") if "valid/loss" in r][-1]
    assert again["iter"] == last["iter"] == 6
    assert again["valid/loss"] == pytest.approx(last["valid/loss"], rel=1e-5)


@pytest.mark.parametrize(("code", "reason"), REFUSALS)
def test_pretrain_into_a_folder_it_may_not_write_trains_nothing(
    tiny_dataset, tmp_path, monkeypatch, code, reason
):
    config = tmp_path / "config.yaml"
    config.write_text(tiny_config(tiny_dataset, max_iters=6).to_yaml())
    root = tmp_path / "runs"
    root.mkdir()
    with monkeypatch.context() as m:
        WriteFault(root, code).install(m)
        error = one_error_line(invoke("pretrain", "--config", config, "--out", root / "run"))
    assert reason in error
    assert list(root.rglob("*")) == []


# -- train-rl ----------------------------------------------------------------------------
def test_train_rl_on_a_disk_that_fills_keeps_a_checkpoint_and_resumes(tmp_path, monkeypatch):
    config = tmp_path / "rl.yaml"
    rl = tiny_rl_config(reward="debris_height", steps=400, checkpoint_every=100, eval_every=400)
    config.write_text(rl.to_yaml())
    clean, full = tmp_path / "clean", tmp_path / "full"
    total = bytes_written(
        monkeypatch, clean, lambda: invoke("train-rl", "--config", config, "--out", clean)
    )
    with monkeypatch.context() as m:
        fault = WriteFault(full, errno.ENOSPC, budget=total * 2 // 3).install(m)
        error = one_error_line(invoke("train-rl", "--config", config, "--out", full))
    assert fault.hits >= 1
    assert "No space left on device" in error or "is the disk full?" in error
    # The file's embodiment and reward were used, without --embodiment and --reward.
    assert "reward: debris_height" in (clean / "config.yaml").read_text()
    assert (full / "checkpoints" / "latest.pt").is_file()
    result = invoke("train-rl", "--resume", "--out", full)
    assert result.exit_code == 0, result.output
    evals = [r for r in read_jsonl(full / "metrics.jsonl") if "eval/return" in r]
    assert evals and evals[-1]["step"] == 400


@pytest.mark.parametrize(("code", "reason"), REFUSALS)
def test_train_rl_into_a_folder_it_may_not_write_trains_nothing(
    tmp_path, monkeypatch, code, reason
):
    config = tmp_path / "rl.yaml"
    config.write_text(tiny_rl_config(reward="debris_height").to_yaml())
    root = tmp_path / "runs"
    root.mkdir()
    with monkeypatch.context() as m:
        WriteFault(root, code).install(m)
        error = one_error_line(invoke("train-rl", "--config", config, "--out", root / "rl"))
    assert reason in error
    assert list(root.rglob("*")) == []


# -- visualize ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def goal_run(tiny_dataset, tmp_path_factory) -> Path:
    run = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path_factory.mktemp("v") / "run")
    embed_goal(run)
    return run


@pytest.mark.parametrize(
    ("code", "budget", "reason"),
    [(errno.ENOSPC, 100, "No space left on device"), *[(c, 0, r) for c, r in REFUSALS]],
)
def test_visualize_reward_that_cannot_write_its_figure_leaves_none(
    goal_run, tiny_dataset, tmp_path, monkeypatch, code, budget, reason
):
    video = tiny_dataset / "valid" / "gripper" / "4"
    out = tmp_path / "figs" / "reward.png"
    with monkeypatch.context() as m:
        WriteFault(tmp_path, code, budget).install(m)
        error = one_error_line(invoke("visualize", "reward", video, "--run", goal_run, "-o", out))
    assert reason in error
    assert not out.exists()
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]  # no half-written figure
