"""Stopping the local backend's workers: a driver's SIGTERM lets a running cell save its
checkpoint and every worker exit, an idle one beside it included. Before, the idle
worker died holding the task queue's lock, the pool signalled the running cell again
mid-save, and the driver waited for ever on a worker blocked on that lock."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest
from conftest import wait_for

from xirl_core.stop_requests import stop_requests
from xirl_core.sweep.backends import LocalBackend
from xirl_core.sweep.grid import Resources

pytestmark = pytest.mark.slow  # worker processes stopped mid-cell and waited for

ONE_CPU = Resources(cpus=1)


def stand_in_cell(task: dict) -> dict:
    """A quick cell, or a training loop that saves for a second once asked to stop."""
    if task["kind"] == "quick":
        return {"id": task["id"], "status": "done", "seconds": 0.0}
    folder = Path(task["folder"])
    with stop_requests() as stop:
        (folder / "started").write_text(str(os.getpid()))
        while not stop.requested:
            time.sleep(0.05)
        time.sleep(1.0)  # the checkpoint's save: a second signal here would cut it short
        (folder / "checkpoint").write_text("saved")
        stop.stop()
    return {"id": task["id"], "status": "done", "seconds": 1.0}


def start_training(backend: LocalBackend, folder: Path):
    handle = backend.submit({"id": "train", "kind": "loop", "folder": str(folder)}, ONE_CPU)
    assert wait_for((folder / "started").is_file, 120), "the training cell never started"
    return handle, int((folder / "started").read_text())


def test_abandoning_stops_a_running_cell_at_its_checkpoint_beside_an_idle_worker(tmp_path):
    backend = LocalBackend(jobs=2, run=stand_in_cell)
    quick = backend.submit({"id": "quick", "kind": "quick"}, ONE_CPU)
    start_training(backend, tmp_path)
    [(_, result)] = backend.wait([quick])
    assert result["status"] == "done"  # its worker now idles, waiting for work
    processes = list(backend.pool._processes.values())
    assert len(processes) == 2
    closing = threading.Thread(target=backend.close, kwargs={"abandon": True}, daemon=True)
    closing.start()
    closing.join(60)
    hung = closing.is_alive()
    for process in processes:  # never leave a hung test's workers behind
        if process.is_alive():
            process.kill()
    assert not hung, "close(abandon=True) hung"
    assert (tmp_path / "checkpoint").read_text() == "saved"
    assert [p.exitcode for p in processes] == [0, 0]  # exited, not killed


def test_a_signalled_worker_fails_its_cell_and_runs_the_next(tmp_path):
    backend = LocalBackend(jobs=1, run=stand_in_cell)
    try:
        handle, worker = start_training(backend, tmp_path)
        os.kill(worker, signal.SIGTERM)
        [(_, result)] = backend.wait([handle])
        assert result["status"] == "failed"
        assert result["error"] == "interrupted (stopped by SIGTERM)"
        assert (tmp_path / "checkpoint").read_text() == "saved"
        after = backend.submit({"id": "next", "kind": "quick"}, ONE_CPU)
        [(_, result)] = backend.wait([after])
        assert result["status"] == "done"
        assert list(backend.pool._processes) == [worker]  # the same worker, whole
    finally:
        backend.close()
