"""``run_sweep``: run a plan's cells on a backend, dependencies first, each cell once.

Cells already done (``Plan.status``) are skipped; the others start as soon as every
cell they depend on is done, up to the backend's capacity (in slots: a cell takes
``backend.slots`` of its stage's resources). Of the cells ready at once, the latest
stage goes first (train-rl before eval-alignment before embed-goal before
pretrain; within a stage the interrupted cells, which left checkpoints, before the
untouched ones, else plan order): a grid that takes days then finishes whole
chains, an encoder and its RL seeds, one after another, so a report made in the
middle of it has complete rows rather than every encoder and no learning curve, and
a sweep restarted with more cells finishes the runs it had half done before it
begins new ones (rather than leaving a half-done run waiting a whole run's time); a
ready cell that needs more slots than are free waits for them, and the cells after it
in that order wait behind it (else a stream of one-slot cells could starve it). While
nothing runs, the widest ready cells go first: an idle backend is the one moment a cell
needing every slot surely fits, and a one-slot RL cell started before a two-slot collect
would make the collect, and all that needs its data, wait for the RL cell's whole run. A
failed cell does not stop the sweep: the cells depending on it, directly or not, are
skipped and reported as such, and everything else runs. ``on_event`` hears of every
cell that starts, finishes, fails or is skipped, in the driver process, so a CLI can
draw it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from xirl_core.folder_lock import folder_lock
from xirl_core.sweep.backends import Backend
from xirl_core.sweep.grid import STAGE_NAMES
from xirl_core.sweep.plan import Cell, Plan, write_plan

Outcome = Literal["done before", "done", "failed", "skipped"]
# The driver's own lock file, not a run's ".lock" (a cell may run in the driver's process
# on a folder of its own), and the name drivers have always locked.
LOCK_NAME = ".sweep.lock"


@dataclass(frozen=True)
class CellEvent:
    """``start``, ``done``, ``failed`` (with ``error``) or ``skipped`` (with ``error``:
    which dependency failed)."""

    kind: Literal["start", "done", "failed", "skipped"]
    cell: Cell
    seconds: float | None = None
    error: str | None = None
    log: str | None = None  # absolute path of the cell's log


@dataclass
class SweepResult:
    """What happened to every cell of the plan."""

    plan: Plan
    outcomes: dict[str, Outcome] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)  # id -> one line
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(o in ("done", "done before") for o in self.outcomes.values())

    def counts(self) -> dict[str, dict[str, int]]:
        """stage -> outcome -> number of cells."""
        out: dict[str, dict[str, int]] = {}
        for cell in self.plan:
            row = out.setdefault(cell.stage, {})
            outcome = self.outcomes.get(cell.id, "skipped")
            row[outcome] = row.get(outcome, 0) + 1
        return out


def run_sweep(
    plan: Plan,
    backend: Backend,
    on_event: Callable[[CellEvent], None] | None = None,
    only: Plan | None = None,
) -> SweepResult:
    """Run every cell of ``plan`` that is not done, or of its slice ``only``
    (``Plan.select``); writes ``sweep.json`` first, always the whole plan, so that a
    report of the folder covers the grid whatever slice ran last."""
    try:
        # One driver per sweep folder (two would run the same cells into the same folders).
        with folder_lock(plan.out, "sweep", LOCK_NAME):
            write_plan(plan)
            result = _run(only or plan, backend, on_event or (lambda _event: None))
    except BaseException:  # interrupted (Ctrl-C, SIGTERM): the running cells stop too
        backend.close(abandon=True)
        raise
    backend.close()
    return result


def _run(plan: Plan, backend: Backend, emit: Callable[[CellEvent], None]) -> SweepResult:
    result = SweepResult(plan)
    statuses = plan.status()
    for cell_id, status in statuses.items():
        if status == "done":
            result.outcomes[cell_id] = "done before"
    pending = [c for c in plan if c.id not in result.outcomes]
    interrupted = {cell_id for cell_id, status in statuses.items() if status == "partial"}

    def first(cell: Cell) -> tuple[int, bool]:
        return -STAGE_NAMES.index(cell.stage), cell.id not in interrupted

    running: dict[Any, Cell] = {}
    taken: dict[Any, int] = {}  # handle -> the slots its cell holds
    capacity = backend.capacity()
    while pending or running:
        waiting = False  # a ready cell found too few free slots: the rest wait behind it
        order = sorted(pending, key=first)
        if not running:  # stable: latest stage first among cells of one width
            order.sort(key=lambda c: -backend.slots(plan.grid.resources(c.stage)))  # type: ignore[union-attr]
        for cell in order:
            failed_dep = next(
                (d for d in cell.deps if result.outcomes.get(d) in ("failed", "skipped")),
                None,
            )
            if failed_dep is not None:
                pending.remove(cell)
                result.outcomes[cell.id] = "skipped"
                why = f"needs {plan.by_id[failed_dep].label}, which did not finish"
                result.errors[cell.id] = why
                emit(CellEvent("skipped", cell, error=why))
                continue
            ready = all(result.outcomes.get(d) in ("done", "done before") for d in cell.deps)
            if not ready or waiting:
                continue
            resources = plan.grid.resources(cell.stage)  # type: ignore[union-attr]
            need = backend.slots(resources)
            if capacity is not None and sum(taken.values()) + need > capacity:
                waiting = True
                continue
            pending.remove(cell)
            handle = backend.submit(plan.task(cell), resources)
            running[handle], taken[handle] = cell, need
            emit(CellEvent("start", cell, log=str(plan.abs(cell.log))))
        if not running:  # unreachable in dependency order; never wait on nothing
            for cell in pending:
                result.outcomes[cell.id] = "skipped"
                result.errors[cell.id] = "its dependencies never finished"
            break
        for handle, outcome in backend.wait(list(running)):
            cell = running.pop(handle)
            del taken[handle]
            seconds = outcome.get("seconds")
            if seconds is not None:
                result.seconds[cell.id] = seconds
            log = str(plan.abs(cell.log))
            if outcome["status"] == "done":
                result.outcomes[cell.id] = "done"
                emit(CellEvent("done", cell, seconds, log=log))
            else:
                result.outcomes[cell.id] = "failed"
                result.errors[cell.id] = outcome.get("error") or "failed"
                emit(CellEvent("failed", cell, seconds, result.errors[cell.id], log))
    return result
