"""Workers that cannot outlive their parent: a driver killed with SIGKILL (which it cannot
catch) leaves no worker behind, a running cell still saves its checkpoint, and the
rerun takes the folders at once. Before, the workers ran on under pid 1, holding their
folders, and the rerun failed the cell with "another xirl pretrain is running"."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import alive, children_of, long_pretraining_grid, wait_for

from xirl_core.sweep import build_plan, load_grid

pytestmark = pytest.mark.slow  # real drivers and workers killed and waited for

XIRL = [sys.executable, "-c", "from xirl_cli.main import run; run()"]

# A sweep driver with two workers: one runs test_sweep_stop's training loop, which
# saves a checkpoint for a second once asked to stop (a second signal would cut it
# short), the other has run a quick cell.
DRIVER = """
import sys
import time
from pathlib import Path

sys.path.insert(0, sys.argv[2])
from test_sweep_stop import stand_in_cell

from xirl_core.sweep.backends import LocalBackend
from xirl_core.sweep.grid import Resources

if __name__ == "__main__":
    folder = Path(sys.argv[1])
    backend = LocalBackend(jobs=2, run=stand_in_cell)
    one = Resources(cpus=1)
    quick = backend.submit({"id": "quick", "kind": "quick"}, one)
    backend.submit({"id": "train", "kind": "loop", "folder": str(folder)}, one)
    backend.wait([quick])
    while not (folder / "started").is_file():
        time.sleep(0.05)
    (folder / "workers").write_text(" ".join(map(str, backend.pool._processes)))
    time.sleep(600)
"""


def kill_and_reap(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)


def survivors_of_kill(process: subprocess.Popen, workers: list[int]) -> list[int]:
    """SIGKILL ``process``; those of its ``workers`` still running a minute later."""
    kill_and_reap(process)
    wait_for(lambda: not any(map(alive, workers)), 60)
    return [pid for pid in workers if alive(pid)]


def kill_all(processes: list[subprocess.Popen | None], pids: list[int]) -> None:
    """Never leave a failed test's processes behind."""
    for process in processes:
        if process is not None:
            process.kill()
    for pid in pids:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


def test_workers_of_a_killed_driver_exit_and_a_running_cell_saves_first(tmp_path):
    script = tmp_path / "driver.py"
    script.write_text(DRIVER)
    tests = str(Path(__file__).resolve().parent)
    driver = subprocess.Popen([sys.executable, str(script), str(tmp_path), tests])
    workers: list[int] = []
    try:
        assert wait_for((tmp_path / "workers").is_file, 120), "the workers never started"
        workers = [int(pid) for pid in (tmp_path / "workers").read_text().split()]
        assert len(workers) == 2 and all(map(alive, workers))
        survivors = survivors_of_kill(driver, workers)
    finally:
        kill_all([driver], workers)
    assert survivors == [], "a worker outlived its driver"
    assert (tmp_path / "checkpoint").read_text() == "saved"


def test_a_sweep_rerun_after_kill_9_takes_the_running_cells_folder(tmp_path):
    grid = long_pretraining_grid(tmp_path)
    out = tmp_path / "sweep"
    encoder = build_plan(load_grid(grid), out).of_stage("pretrain")[0]
    lock = out / encoder.path / ".lock"
    command = [*XIRL, "sweep", str(grid), "-o", str(out), "--jobs", "2", "--only", "tcc-*"]

    def holder() -> int | None:
        text = lock.read_text().strip() if lock.is_file() else ""
        return int(text) if text.isdigit() else None

    first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rerun, worker = None, None
    try:
        assert wait_for(lambda: holder() is not None, 180), "the pretraining cell never started"
        worker = holder()
        kill_and_reap(first)
        rerun = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        took = wait_for(lambda: holder() not in (None, worker), 240)
        old_gone = not alive(worker)
        rerun.send_signal(signal.SIGTERM)
        output, _ = rerun.communicate(timeout=120)
    finally:
        kill_all([first, rerun], [worker] if worker else [])
    assert old_gone, "the killed driver's worker trained on"
    assert took, f"the rerun never took the cell's folder: {output}"
    assert "another xirl" not in output
    # Both stopped at a checkpoint: the orphan when its driver died, the rerun's worker
    # when the test stopped it.
    assert (out / encoder.log).read_text().count("(stopped by SIGTERM)") == 2


def test_collect_workers_exit_with_a_killed_collect(tmp_path):
    out = tmp_path / "ds"
    tiny = ["--image-size", "32", "--policy", "random", "--max-steps", "4"]
    collect = subprocess.Popen(
        [*XIRL, "collect", "--embodiments", "longstick", "--out", str(out), "--workers", "2"]
        + [*tiny, "--num-demos", "100000"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[int] = []
    try:
        started = wait_for(lambda: any((out / "train" / "longstick").glob("*")), 180)
        assert started, "collect never wrote a demo"
        workers = children_of(collect.pid)
        assert len(workers) >= 2  # the two workers (and multiprocessing's tracker)
        survivors = survivors_of_kill(collect, workers)
    finally:
        kill_all([collect], workers)
    assert survivors == [], "a worker outlived collect"
