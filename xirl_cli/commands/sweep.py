"""``xirl sweep GRID.yaml``: run a grid of experiments, each cell once (docs/guide/sweep.md).

The grid names the axes (algorithms, embodiments, seeds, presets, variants) and the
stages; every cell gets a stable ID from its resolved config, so a rerun skips what is
done and resumes what was interrupted. ``--dry-run`` prints the plan and runs nothing.
"""

from __future__ import annotations

import shlex
import sys
from datetime import datetime
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from xirl_cli.errors import user_errors
from xirl_cli.interrupts import EXIT_INTERRUPTED, terminate_as_interrupt
from xirl_cli.progress import RunProgress
from xirl_core.folder_lock import check_unlocked
from xirl_core.sweep.backends import BACKENDS
from xirl_core.sweep.grid import STAGE_NAMES, load_grid

STATUS_STYLE = {"done": "green", "partial": "yellow", "todo": "default"}


def default_out(grid_file: Path, name: str | None) -> Path:
    """``sweeps/{grid name}``."""
    return Path("sweeps") / (name or grid_file.stem)


class SweepProgress:
    """A bar over the cells to run, and a line above it for each cell that starts,
    finishes, fails or is skipped. Starts at the first event."""

    def __init__(self, total: int, console: Console) -> None:
        self.progress = RunProgress(console, ("running",))
        self.progress.add("sweep", total)  # no rate: cells take minutes to hours
        self.running = 0

    def __call__(self, event) -> None:
        cell = event.cell
        now = datetime.now().strftime("%H:%M:%S")
        head = f"{now} {event.kind:<8} {cell.stage:<15} {cell.label}"
        if event.kind == "start":
            self.running += 1
            line = head
        elif event.kind == "done":
            self.running -= 1
            line = f"{head}  ({event.seconds:.1f} s)"
        elif event.kind == "failed":
            self.running -= 1
            line = f"{head}  {event.error}  (log: {event.log})"
        else:
            line = f"{head}  ({event.error})"
        self.progress.print(line)
        advance = 0 if event.kind == "start" else 1
        self.progress.update("sweep", advance=advance, running=f"running {self.running}")

    def stop(self) -> None:
        self.progress.stop()


def sweep(
    grid_file: Annotated[
        Path, typer.Argument(metavar="GRID", help="A grid file (YAML): axes and stages.")
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Sweep folder (default: sweeps/{grid name})."),
    ] = None,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="Print the plan and each cell's status; run nothing.")
    ] = False,
    backend: Annotated[str, typer.Option(help=f"{BACKENDS.spoken()}.")] = "local",
    jobs: Annotated[
        int | None,
        typer.Option(
            help="local: slots, a cell taking its stage's resources.cpus (default: 1); "
            "ray: cells at once (default: as resources allow)."
        ),
    ] = None,
    ray_address: Annotated[
        str | None,
        typer.Option(help="Ray cluster address (default: RAY_ADDRESS, else a local instance)."),
    ] = None,
    only: Annotated[
        list[str] | None,
        typer.Option(
            "--only",
            metavar="PATTERN",
            help="Run only the cells whose name matches (shell-style: 'tcn-*', "
            "'*-longstick-s0') and what they need; repeatable.",
        ),
    ] = None,
) -> None:
    """Run a grid of experiments: every cell once, dependencies first, resumably.

    Resumes by itself: the same command again skips the cells that are done and
    continues the interrupted ones (there is no --resume).
    """
    with user_errors(as_settings=True):
        grid = load_grid(grid_file)
        from xirl_core.sweep.plan import build_plan

        folder = out if out is not None else default_out(grid_file, grid.name)
        plan = build_plan(grid, folder)
        work = plan.select(only) if only else plan
        every = plan.status()
        status = {c.id: every[c.id] for c in work}
        if dry_run:
            print_plan(work, status)
            return
        from xirl_core.sweep import make_backend, run_sweep
        from xirl_core.sweep.runner import LOCK_NAME

        check_unlocked(plan.out, "sweep", LOCK_NAME)  # before a backend starts, or a line
        runner = make_backend(backend, jobs, ray_address)
        todo = sum(s != "done" for s in status.values())
        sliced = f" (--only: {len(work.cells)} of {len(plan.cells)})" if only else ""
        typer.echo(
            f"sweep {grid.name}: {len(work.cells)} cells{sliced}, {todo} to run, in {plan.out} "
            f"(backend {backend})",
            err=True,
        )
        progress = SweepProgress(todo, Console(stderr=True))
        try:
            with terminate_as_interrupt():
                result = run_sweep(plan, runner, on_event=progress, only=work if only else None)
        except KeyboardInterrupt:
            progress.stop()
            where = [shlex.quote(str(grid_file)), "--out", shlex.quote(str(folder))]
            again = " ".join(where + rerun_args(backend, jobs, ray_address, only))
            typer.echo(
                "interrupted: finished cells are kept and interrupted ones resume from their "
                f"checkpoints; run `xirl sweep {again}` again",
                err=True,
            )
            raise typer.Exit(EXIT_INTERRUPTED) from None
        finally:
            progress.stop()
    print_summary(result)
    if not result.ok:
        raise typer.Exit(1)


def rerun_args(
    backend: str, jobs: int | None, ray_address: str | None, only: list[str] | None
) -> list[str]:
    """The options that chose this run's cells and where they ran, for the line that says
    how to continue it."""
    args = [] if backend == "local" else ["--backend", backend]
    if jobs is not None:
        args += ["--jobs", str(jobs)]
    if ray_address is not None:
        args += ["--ray-address", shlex.quote(ray_address)]
    for pattern in only or []:
        args += ["--only", shlex.quote(pattern)]
    return args


def _console() -> Console:
    # A plan's table needs more than the 80 columns a pipe is given by default.
    return Console(width=None if sys.stdout.isatty() else 160)


def print_plan(plan, status: dict[str, str]) -> None:
    """The cells (stage, folder, what, status), then the counts per stage."""
    table = Table(title=f"plan of {plan.out}")
    for name in ("stage", "cell", "what", "status"):
        table.add_column(name)
    for cell in plan:
        state = status[cell.id]
        table.add_row(cell.stage, cell.label, cell.what, f"[{STATUS_STYLE[state]}]{state}[/]")
    console = _console()
    console.print(table)
    for line in count_lines(plan, status):
        console.print(line, markup=False, highlight=False)


def count_lines(plan, status: dict[str, str]) -> list[str]:
    """One line per stage: its cells and how many are done, partial, todo."""
    lines = []
    for stage in STAGE_NAMES:
        cells = plan.of_stage(stage)
        if not cells:
            continue
        states = [status[c.id] for c in cells]
        counts = ", ".join(f"{states.count(s)} {s}" for s in ("done", "partial", "todo"))
        untrained = sum(not c.trains for c in cells)
        if untrained:
            plural = "s" if untrained > 1 else ""
            shown = f"{len(cells) - untrained} trainings + {untrained} untrained encoder{plural}"
        else:
            shown = f"{len(cells)} cell{'s' if len(cells) > 1 else ''}"
        lines.append(f"{stage}: {shown} ({counts})")
    total = list(status.values())
    lines.append(
        f"total: {len(total)} cells, {total.count('done')} done, {total.count('partial')} "
        f"partial, {total.count('todo')} todo"
    )
    return lines


def print_summary(result) -> None:
    """Per stage what happened, then every failed and skipped cell with why."""
    table = Table(title="sweep summary")
    columns = ("done before", "done", "failed", "skipped")
    table.add_column("stage")
    for name in columns:
        table.add_column(name, justify="right")
    for stage, counts in result.counts().items():
        table.add_row(stage, *(str(counts.get(c, 0)) for c in columns))
    _console().print(table)
    plan = result.plan
    for cell in plan:
        outcome = result.outcomes.get(cell.id)
        if outcome == "failed":
            typer.echo(
                f"failed: {cell.stage} {cell.label}: {result.errors[cell.id]} "
                f"(log: {plan.abs(cell.log)})"
            )
        elif outcome == "skipped":
            typer.echo(f"skipped: {cell.stage} {cell.label}: {result.errors.get(cell.id, '')}")
    typer.echo(f"sweep folder: {plan.out}")
    if result.ok:
        typer.echo(f"next: xirl report {plan.out} -o {plan.out / 'report'}")
