"""SIGTERM (``kill``, a cluster scheduler's pre-emption) ends a long command as Ctrl-C
does: exit 130 and the line that says how to continue. A sweep driver stops its
running cells with it, leaving their folders free for the rerun; before, the driver
died at once and its worker trained on."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest
from conftest import alive, children_of, long_pretraining_grid, tiny_pretrain_args, wait_for

from xirl_core.folder_lock import check_unlocked
from xirl_core.sweep import build_plan, load_grid

XIRL = [sys.executable, "-c", "from xirl_cli.main import run; run()"]

pytestmark = pytest.mark.slow  # real commands signalled and waited for


def test_sigterm_stops_the_driver_and_its_running_cell(tmp_path):
    grid = long_pretraining_grid(tmp_path)
    out = tmp_path / "sweep"
    encoder = build_plan(load_grid(grid), out).of_stage("pretrain")[0]
    lock = out / encoder.path / ".lock"
    driver = subprocess.Popen(
        [*XIRL, "sweep", str(grid), "-o", str(out), "--jobs", "1", "--only", "tcc-*"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        started = wait_for(lambda: lock.is_file() and lock.read_text().strip(), 180)
        assert started, "the pretraining cell never started"
        worker = int(lock.read_text().strip())
        assert worker != driver.pid and alive(worker)
        children = children_of(driver.pid)  # the workers and multiprocessing's tracker
        assert worker in children
        driver.send_signal(signal.SIGTERM)
        _, stderr = driver.communicate(timeout=60)
    finally:
        driver.kill()
    assert driver.returncode == 130, stderr
    assert "interrupted" in stderr
    assert f"--out {out} --jobs 1 --only 'tcc-*'" in stderr  # the rerun, as it was run
    assert "Traceback" not in stderr
    assert wait_for(lambda: not alive(worker), 10), "the cell's worker trained on"
    assert wait_for(lambda: not any(map(alive, children)), 10), "a process outlived the driver"
    log = (out / encoder.log).read_text()
    assert "=== interrupted after" in log and "(stopped by SIGTERM)" in log
    check_unlocked(out / encoder.path, "pretrain")  # the rerun may take the folder
    check_unlocked(out, "sweep", ".sweep.lock")


def test_sigterm_interrupts_a_pretraining_with_the_resume_line(tiny_dataset, tmp_path):
    run = tmp_path / "run"
    args = ["--data", str(tiny_dataset), "--out", str(run), "--max-iters", "1000000"]
    command = [*XIRL, "pretrain", *args, *tiny_pretrain_args(16)]
    pretraining = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: (run / "metrics.jsonl").is_file(), 180), "it never trained"
        pretraining.send_signal(signal.SIGTERM)
        _, stderr = pretraining.communicate(timeout=60)
    finally:
        pretraining.kill()
    assert pretraining.returncode == 130, stderr
    assert f"continue with `xirl pretrain --resume --out {run}`" in stderr
    assert "Traceback" not in stderr
