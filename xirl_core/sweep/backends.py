"""Where cells run: worker processes on this machine, or tasks on a Ray cluster.

Both run the same function, ``execute_cell``, on the same plain-dict tasks, so a cell
gives the same result on either. A backend only starts tasks and says which finished;
the order (dependencies first) and what to skip is ``runner.run_sweep``'s business.

- ``local``: ``jobs`` slots on a pool of worker processes (spawned, not forked:
  pymunk, OpenCV and torch hold native state a fork would copy mid-use); a cell takes
  its stage's ``resources.cpus`` slots (rounded up, at least 1, at most ``jobs``), so a
  collect with 2 workers does not run beside a pretraining on 2 cores; a worker runs
  one cell at a time and is reused for the next. Stopped (``close(abandon=True)``),
  the driver sends each worker SIGTERM: a running cell stops at its next step with a
  checkpoint (``xirl_core.stop_requests``), an idle worker ignores it, and every worker
  then exits; one still running after ``STOP_GRACE_S`` is killed. A driver killed
  outright (``kill -9``) signals nobody: its workers then get one SIGTERM on their
  own (``xirl_core.orphans``), a running cell saves its checkpoint and its worker
  exits, an idle one exits at once, so the rerun finds the folders free.
- ``ray``: one Ray task per cell with the stage's ``resources`` (CPUs, GPUs), on the
  cluster at ``address`` or, without one, on the instance this process is attached to
  or a local one it starts. The sweep folder must be on storage every node sees.
  Ray is an optional extra: ``pip install 'xirl[ray]'``.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import socket
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

from xirl_core.errors import XirlError
from xirl_core.orphans import exit_with_parent, parent_gone
from xirl_core.registry import Registry
from xirl_core.sweep.cells import STOP_GRACE_S, execute_cell
from xirl_core.sweep.grid import Resources

Result = dict[str, Any]
# How long a Ray address may take to accept a connection: a cluster's head answers in
# milliseconds, a far one in well under a second.
RAY_CONNECT_TIMEOUT_S = 5.0


class Backend(Protocol):
    """Starts cells (``submit``) and hands back the results of finished ones (``wait``)."""

    def capacity(self) -> int | None:
        """Slots it fills at once (None: as many cells as the cluster's resources allow)."""

    def slots(self, resources: Resources) -> int:
        """How many of ``capacity`` slots a cell with ``resources`` takes."""

    def submit(self, task: dict[str, Any], resources: Resources) -> Any:
        """Start ``execute_cell(task)``; returns a handle for ``wait``."""

    def wait(self, handles: list[Any]) -> list[tuple[Any, Result]]:
        """Block until at least one of ``handles`` finished; (handle, result) of each."""

    def close(self, abandon: bool = False) -> None:
        """Stop what this backend started: after the running cells finish, or, with
        ``abandon`` (the driver interrupted), at once."""


def local_slots(resources: Resources, jobs: int) -> int:
    """The local backend's slots for a cell: its CPUs rounded up, at least 1, at most
    ``jobs``."""
    return min(jobs, max(1, math.ceil(resources.cpus)))


def _failed(task_id: str, error: str) -> Result:
    return {"id": task_id, "status": "failed", "seconds": None, "error": error}


# True in a local worker while it runs a cell (each worker is its own process).
_cell_running = False


def _on_stop_signal(signum: int, frame: object) -> None:
    """A worker's SIGINT and SIGTERM: they interrupt a running cell, as by default, and
    end an idle worker whose driver is gone. An idle worker of a live driver ignores
    them: it waits for its next task holding the task queue's lock; killed there, it
    leaves the lock taken, and the next worker to finish a cell blocks on it for ever,
    its driver with it (the pool, seeing a worker die, also signals the others again,
    which cuts short the checkpoint a running cell was writing). Without a driver there
    is no pool left to keep whole."""
    if _cell_running:
        raise KeyboardInterrupt(f"stopped by {signal.Signals(signum).name}")
    if parent_gone():
        os._exit(0)


def _init_worker() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _on_stop_signal)
    exit_with_parent(signal.SIGTERM, STOP_GRACE_S)


def _work(run: Callable[[dict[str, Any]], Result], task: dict[str, Any]) -> Result:
    """``run(task)`` in a worker; a stop signal makes the cell a failed one, so the worker
    stays whole and exits when its pool shuts down, or at once when its driver died
    (nobody is left to take the result or send the next task)."""
    global _cell_running
    _cell_running = True
    try:
        return run(task)
    except KeyboardInterrupt as exc:
        return _failed(task["id"], f"interrupted ({exc or 'a stop signal'})")
    finally:
        _cell_running = False
        if parent_gone():
            os._exit(0)


class LocalBackend:
    """``run`` is what a worker does with a task: ``execute_cell`` (tests give a
    stand-in)."""

    def __init__(
        self, jobs: int = 1, run: Callable[[dict[str, Any]], Result] = execute_cell
    ) -> None:
        if jobs < 1:
            raise XirlError(f"--jobs must be at least 1, got {jobs}")
        self.jobs = jobs
        self.run = run
        self.pool = ProcessPoolExecutor(
            jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
        )
        self.ids: dict[Future, str] = {}

    def capacity(self) -> int | None:
        return self.jobs

    def slots(self, resources: Resources) -> int:
        return local_slots(resources, self.jobs)

    def submit(self, task: dict[str, Any], resources: Resources) -> Future:
        future = self.pool.submit(_work, self.run, task)
        self.ids[future] = task["id"]
        return future

    def wait(self, handles: list[Future]) -> list[tuple[Future, Result]]:
        finished, _ = wait(handles, return_when=FIRST_COMPLETED)
        out = []
        for future in finished:
            try:
                result = future.result()
            except Exception as exc:  # noqa: BLE001 (a worker killed, e.g. out of memory)
                result = _failed(self.ids[future], f"worker process failed: {exc}")
            out.append((future, result))
            del self.ids[future]
        return out

    def close(self, abandon: bool = False) -> None:
        if abandon:
            # A driver stopped by SIGTERM (a scheduler's, a kill) would otherwise leave
            # its workers training with no driver to record them, holding their folders
            # against the rerun. The pool keeps no public list of its processes.
            processes = list((self.pool._processes or {}).values())
            # The pool's manager thread reaps the workers too; a worker it reaped an
            # instant before our join reads as still running until it records the exit
            # code, so close waits for it as well: after close, every worker has one.
            manager = self.pool._executor_manager_thread
            for process in processes:
                process.terminate()
            self.pool.shutdown(wait=False, cancel_futures=True)
            deadline = time.monotonic() + STOP_GRACE_S
            try:
                for process in processes:
                    process.join(max(0.0, deadline - time.monotonic()))
                if manager is not None:
                    manager.join(max(0.0, deadline - time.monotonic()))
            finally:  # past the grace, or interrupted again: at once
                for process in processes:
                    if process.is_alive():
                        process.kill()
        self.pool.shutdown(wait=True, cancel_futures=True)


class RayBackend:
    def __init__(self, address: str | None = None, jobs: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise XirlError(
                "the ray backend needs Ray, an optional extra: pip install 'xirl[ray]'"
            ) from None
        self.ray = ray
        self.jobs = jobs
        self.started = False
        if not ray.is_initialized():
            _check_reachable(address or os.environ.get("RAY_ADDRESS"))
            try:
                if address:
                    ray.init(address=address)
                else:  # attach to RAY_ADDRESS's cluster, else start one here
                    ray.init(include_dashboard=False)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = address or "a local Ray instance"
                raise XirlError(f"cannot start or reach {where}: {exc}") from exc
            self.started = True
        self.remote = ray.remote(execute_cell)
        self.ids: dict[Any, str] = {}

    def capacity(self) -> int | None:
        return self.jobs

    def slots(self, resources: Resources) -> int:
        return 1  # --jobs caps cells; Ray itself fits them to the cluster's resources

    def submit(self, task: dict[str, Any], resources: Resources) -> Any:
        ref = self.remote.options(
            num_cpus=resources.cpus, num_gpus=resources.gpus, max_retries=0
        ).remote(task)
        self.ids[ref] = task["id"]
        return ref

    def wait(self, handles: list[Any]) -> list[tuple[Any, Result]]:
        ready, _ = self.ray.wait(handles, num_returns=1)
        out = []
        for ref in ready:
            try:
                result = self.ray.get(ref)
            except Exception as exc:  # noqa: BLE001 (the task's worker died)
                first = " ".join(str(exc).split())[:300]
                result = _failed(self.ids[ref], f"ray task failed: {first}")
            out.append((ref, result))
            del self.ids[ref]
        return out

    def close(self, abandon: bool = False) -> None:
        if abandon:
            for ref in list(self.ids):
                self.ray.cancel(ref, force=True)
        if self.started:
            self.ray.shutdown()


def _check_reachable(address: str | None) -> None:
    """Refuse a Ray address ``HOST:PORT`` (or ``ray://HOST:PORT``) where nothing accepts a
    connection within ``RAY_CONNECT_TIMEOUT_S``: ``ray.init`` would retry for minutes,
    printing warnings, before it gives up. ``auto``, ``local`` and no address (a local
    instance) are Ray's to resolve."""
    if address is None:
        return
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or target in ("auto", "local"):
        return
    if not port.isdigit():
        raise XirlError(f"invalid Ray address {address!r}: expected HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), RAY_CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        why = exc.strerror or str(exc) or type(exc).__name__
        raise XirlError(
            f"cannot reach the Ray cluster at {address}: {why} (is `ray start --head` "
            "running there?)"
        ) from None


BACKENDS: Registry[Callable[..., Backend]] = Registry(
    "backend",
    {
        "local": lambda jobs=None, address=None: LocalBackend(1 if jobs is None else jobs),
        "ray": lambda jobs=None, address=None: RayBackend(address, jobs),
    },
    descriptions={"local": "worker processes here", "ray": "tasks on a Ray cluster"},
)


def make_backend(name: str, jobs: int | None = None, address: str | None = None) -> Backend:
    """The backend ``name`` (local or ray); ``address`` is Ray's only."""
    build = BACKENDS.get(name)
    if address is not None and name != "ray":
        raise XirlError("--ray-address is for --backend ray")
    if jobs is not None and jobs < 1:
        raise XirlError(f"--jobs must be at least 1, got {jobs}")
    return build(jobs=jobs, address=address)
