"""A failure to write (no space, no permission, read-only, a file where a folder should
be) is one ``error:`` line and exit 1 in every command, checked before the work where
the output path is known up front, with what was finished kept."""

from __future__ import annotations

import errno
import json
import os

import pytest
import typer
from test_pretrain import tiny_config
from typer.testing import CliRunner

from xirl_cli.errors import user_errors
from xirl_cli.main import app
from xirl_core.pretrain import pretrain


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def one_error(result) -> str:
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.exit_code == 1 and len(errors) == 1, result.output
    return errors[0]


@pytest.mark.parametrize(
    ("code", "needle"),
    [
        (errno.ENOSPC, "free some space and run again"),
        (errno.EACCES, "Permission denied"),
        (errno.EROFS, "Read-only file system"),
        (errno.ENOTDIR, "Not a directory"),
    ],
)
def test_a_refused_write_is_one_line_naming_the_file(code, needle, capsys):
    with pytest.raises(typer.Exit) as exit_info, user_errors():
        raise OSError(code, os.strerror(code), "/data/run/metrics.jsonl")
    assert exit_info.value.exit_code == 1
    line = capsys.readouterr().err.strip()
    assert line.startswith("error: cannot write /data/run/metrics.jsonl") and needle in line


def test_a_failed_checkpoint_write_is_one_line(capsys):
    message = (
        "[enforce fail at inline_container.cc:603] . PytorchStreamWriter failed writing "
        "file data/0: file write failed"
    )
    with pytest.raises(typer.Exit), user_errors():
        raise RuntimeError(message)
    err = capsys.readouterr().err
    assert "cannot write a checkpoint: file write failed (is the disk full?)" in err


def test_other_errors_still_show_their_traceback():
    with pytest.raises(OSError), user_errors():
        raise OSError(errno.EIO, "Input/output error")
    with pytest.raises(RuntimeError), user_errors():
        raise RuntimeError("a bug")


@pytest.fixture(scope="module")
def run_with_goal(tiny_dataset, tmp_path_factory):
    run = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path_factory.mktemp("w") / "run")
    assert invoke("embed-goal", str(run)).exit_code == 0
    return run


def test_embed_goal_out_of_space_keeps_the_old_reward(run_with_goal, monkeypatch):
    import xirl_core.reward.goal as goal

    before = (run_with_goal / "reward.json").read_text()

    def full(path, *_):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(goal, "atomic_write_json", full)
    error = one_error(invoke("embed-goal", str(run_with_goal)))
    assert "No space left on device" in error and "reward.json" in error
    assert (run_with_goal / "reward.json").read_text() == before
    json.loads(before)


def test_eval_alignment_json_that_cannot_be_written_is_refused_before_the_work(
    run_with_goal, tmp_path, monkeypatch
):
    import xirl_core.evaluation.encoder_report as report

    monkeypatch.setattr(report, "_embed", lambda *a: pytest.fail("embedded frames first"))
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    args = ["eval-alignment", str(run_with_goal), "--rollouts", "0", "--json"]
    assert "is a file, not a folder" in one_error(invoke(*args, str(blocker / "r.json")))
    assert "it is a folder" in one_error(invoke(*args, str(tmp_path)))
