"""One process at a time in a folder (``xirl_core.folder_lock``): a second holder is
refused with one line naming the first one's pid, the lock goes with its holder (exit or
kill), locks on different folders nest, and ``train-rl`` and ``pretrain`` refuse a held
run folder without touching its files."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import tiny_pretrain_args
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import encoder_runs
from xirl_core.errors import RunError, XirlError
from xirl_core.folder_lock import (
    LOCK_NAME,
    check_unlocked,
    folder_lock,
    has_entries,
    wait_unlocked,
)
from xirl_core.pretrain import pretrain
from xirl_core.pretrain.trainer import _Trainer
from xirl_core.sweep.runner import LOCK_NAME as SWEEP_LOCK

pytest.importorskip("fcntl")  # no lock where there is no flock (Windows)

HOLDER = textwrap.dedent(
    """
    import sys, time
    from xirl_core.folder_lock import folder_lock
    with folder_lock(sys.argv[1], "train-rl"):
        print("held", flush=True)
        time.sleep(120)
    """
)


def held_message(what: str, folder: Path, pid: int) -> str:
    return (
        f"another xirl {what} is running in {folder} (pid {pid}); wait for it or use another folder"
    )


def snapshot(root: Path) -> dict[str, bytes]:
    """Relative path -> bytes of every file under ``root``."""
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def errors_of(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("error:")]


@pytest.fixture
def holder(tmp_path):
    """Another process holding the lock of ``tmp_path / "run"``, killable by the test."""
    folder = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert proc.stdout.readline().strip() == "held"
        yield folder, proc
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()


def test_a_second_holder_in_the_same_process_is_refused_and_exit_releases(tmp_path):
    folder = tmp_path / "new" / "run"
    with folder_lock(folder, "pretrain"):
        assert (folder / LOCK_NAME).read_text() == f"{os.getpid()}\n"
        # Another open file description of the same file: flock conflicts in-process too.
        with pytest.raises(XirlError) as refused:
            with folder_lock(folder, "pretrain"):
                pytest.fail("a second holder got the lock")
        assert str(refused.value) == held_message("pretrain", folder, os.getpid())
        with pytest.raises(XirlError, match="another xirl train-rl is running"):
            check_unlocked(folder, "train-rl")
        assert (folder / LOCK_NAME).read_text() == f"{os.getpid()}\n"  # the refusals wrote none
    assert list(folder.iterdir()) == []  # the holder removes its file when it lets go
    check_unlocked(folder, "pretrain")
    with folder_lock(folder, "pretrain"):  # free again
        pass


def test_the_lock_is_released_by_an_exception_in_the_block(tmp_path):
    with pytest.raises(ValueError, match="boom"):
        with folder_lock(tmp_path, "sweep"):
            raise ValueError("boom")
    with folder_lock(tmp_path, "sweep"):
        pass


def test_another_process_is_named_by_pid_and_its_death_releases_the_lock(holder):
    folder, proc = holder
    with pytest.raises(XirlError) as refused:
        with folder_lock(folder, "train-rl"):
            pytest.fail("the lock of a live process was taken")
    assert str(refused.value) == held_message("train-rl", folder, proc.pid)
    with pytest.raises(XirlError, match=rf"\(pid {proc.pid}\)"):
        check_unlocked(folder, "pretrain")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (folder / LOCK_NAME).read_text() == f"{proc.pid}\n"  # a killed holder leaves it
    check_unlocked(folder, "train-rl")  # but not its lock
    with folder_lock(folder, "train-rl"):
        assert (folder / LOCK_NAME).read_text() == f"{os.getpid()}\n"
    assert not (folder / LOCK_NAME).exists()


def test_locks_on_other_folders_or_other_files_nest(tmp_path):
    """A sweep driver holds its ``.sweep.lock`` while a cell runs in its process, on the
    cell's folder or even on the sweep folder's run lock: none blocks another."""
    sweep = tmp_path / "sweep"
    with folder_lock(sweep, "sweep", SWEEP_LOCK):
        with folder_lock(sweep / "pretrain" / "a", "pretrain"):
            with folder_lock(sweep / "rl" / "b", "train-rl"):
                with folder_lock(sweep, "train-rl"):
                    assert {p.name for p in sweep.iterdir()} == {SWEEP_LOCK, LOCK_NAME, "pretrain",
                                                                "rl"}  # fmt: skip
        with pytest.raises(XirlError, match="another xirl sweep is running"):
            with folder_lock(sweep, "sweep", SWEEP_LOCK):
                pass
    assert not (sweep / SWEEP_LOCK).exists()


def test_the_lock_file_is_not_a_foreign_file(tmp_path):
    assert not has_entries(tmp_path / "missing")
    (tmp_path / LOCK_NAME).write_text("123\n")  # left by a killed holder
    assert not has_entries(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    assert has_entries(tmp_path)


def test_an_unwritable_place_is_one_line(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the folder should be")
    with pytest.raises(XirlError, match=f"cannot write to {blocked / 'run'}"):
        with folder_lock(blocked / "run", "pretrain"):
            pass


# -- the commands ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "how", [["--resume"], ["--embodiment", "longstick"]], ids=["resume", "a second run"]
)
def test_train_rl_into_a_held_folder_names_the_holder_and_writes_nothing(holder, how):
    """A second run into the folder is told who trains there, not to add --resume."""
    from xirl_cli.commands.train_rl import resolve_config

    out, proc = holder
    config = resolve_config("longstick", "env", None, None, None, None, "cpu", None,
                            ["num_envs=2", "device=cpu"], 32, 32, 1, None, False)  # fmt: skip
    config.save_yaml(out / "config.yaml")
    (out / "metrics.jsonl").write_text('{"step": 16, "train/updates": 1}\n')
    before = snapshot(out)
    result = CliRunner().invoke(app, ["train-rl", *how, "--out", str(out)])
    assert result.exit_code == 1, result.output
    errors = errors_of(result)
    assert errors == [f"error: {held_message('train-rl', out, proc.pid)}"], result.stderr
    assert "run:" not in result.stderr  # refused before the run is announced
    assert snapshot(out) == before


def test_embed_goal_on_a_run_still_training_is_refused(tiny_dataset, tmp_path):
    out = tmp_path / "run"
    assert (
        CliRunner()
        .invoke(
            app,
            [
                "pretrain",
                "--data",
                str(tiny_dataset),
                "--out",
                str(out),
                "--max-iters",
                "2",
                *tiny_pretrain_args(16),
            ],
        )
        .exit_code
        == 0
    )
    with folder_lock(out, "pretrain"):  # as a `pretrain --resume` holds it while training
        before = snapshot(out)
        result = CliRunner().invoke(app, ["embed-goal", str(out)])
        assert result.exit_code == 1, result.output
        assert errors_of(result) == [f"error: {held_message('pretrain', out, os.getpid())}"]
        assert snapshot(out) == before
    assert CliRunner().invoke(app, ["embed-goal", str(out)]).exit_code == 0  # free again
    assert (out / "reward.json").is_file()


def test_pretrain_into_a_held_folder_is_refused_before_decoding(tiny_dataset, tmp_path):
    out = tmp_path / "run"
    with folder_lock(out, "pretrain"):
        before = snapshot(out)
        args = ["pretrain", "--data", str(tiny_dataset), "--out", str(out), "--max-iters", "2"]
        result = CliRunner().invoke(app, [*args, *tiny_pretrain_args(16)])
        assert result.exit_code == 1, result.output
        assert errors_of(result) == [f"error: {held_message('pretrain', out, os.getpid())}"]
        assert "run:" not in result.stderr  # refused in the cheap checks, never announced
        assert snapshot(out) == before


def test_a_holder_that_comes_after_the_checks_is_caught_at_the_claim(
    tiny_dataset, tmp_path, one_thread
):
    out = tmp_path / "run"
    pretrain(tiny_config(tiny_dataset, max_iters=2), out)
    assert not (out / LOCK_NAME).exists()  # a finished run holds only its own files
    before = snapshot(out)
    with contextlib.ExitStack() as stack:
        # Another process claims the folder after the cheap checks, as the frames decode.
        def claim() -> None:
            stack.enter_context(folder_lock(out, "pretrain"))

        with pytest.raises(XirlError, match=r"another xirl pretrain is running in .*\(pid"):
            pretrain(tiny_config(tiny_dataset, max_iters=4), out, on_start=claim)
        assert {k: v for k, v in snapshot(out).items() if k != LOCK_NAME} == before
    pretrain(tiny_config(tiny_dataset, max_iters=4), out)  # then a resume goes on as before
    assert encoder_runs.load_checkpoint(out)["iteration"] == 4


def test_a_checkpoint_written_while_the_inputs_were_read_stops_the_resume(
    tiny_dataset, tmp_path, monkeypatch, one_thread
):
    out = tmp_path / "run"
    pretrain(tiny_config(tiny_dataset, max_iters=2), out)
    prepare = _Trainer.prepare

    def prepare_while_another_trains(self) -> None:
        prepare(self)
        latest = encoder_runs.latest_checkpoint(out)
        shutil.copy(latest, latest.with_name("iter_0000003.pt"))  # its newer checkpoint

    monkeypatch.setattr(_Trainer, "prepare", prepare_while_another_trains)
    before = snapshot(out)
    with pytest.raises(RunError, match=f"another process trained in {out} while this one"):
        pretrain(tiny_config(tiny_dataset, max_iters=4), out)
    after = snapshot(out)
    assert after.pop("checkpoints/iter_0000003.pt") and after == before


def test_collect_into_a_held_dataset_folder_is_refused(tmp_path):
    from xirl_core.data import collect as collect_mod

    out = tmp_path / "data"
    with folder_lock(out, "collect", name=collect_mod.LOCK_NAME):
        args = ["collect", "--embodiments", "longstick", "--num-demos", "2", "--out", str(out)]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 1, result.output
        assert errors_of(result) == [f"error: {held_message('collect', out, os.getpid())}"]
        assert {p.name for p in out.iterdir()} == {collect_mod.LOCK_NAME}


def test_wait_unlocked_takes_the_folder_once_its_holder_exits(holder):
    folder, proc = holder
    heard = []

    def on_wait(line: str) -> None:  # the holder exits as soon as the wait is announced
        heard.append(line)
        proc.kill()

    wait_unlocked(folder, "train-rl", 120, on_wait=on_wait)
    assert heard == [f"waiting up to 120 s: {held_message('train-rl', folder, proc.pid)}"]
    with folder_lock(folder, "train-rl"):  # free now
        pass


def test_wait_unlocked_refuses_a_folder_still_held_at_its_deadline(holder):
    folder, proc = holder
    with pytest.raises(XirlError) as refused:
        wait_unlocked(folder, "train-rl", 0)
    assert str(refused.value) == held_message("train-rl", folder, proc.pid)
