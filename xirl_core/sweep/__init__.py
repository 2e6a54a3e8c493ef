"""Sweeps: a grid of experiments as cells with stable IDs, run once each, anywhere.

    grid = load_grid("experiments/grids/cpu-cross.yaml")   # axes and stages (grid.py)
    plan = build_plan(grid, Path("sweeps/cpu-cross"))       # cells, IDs, folders (plan.py)
    result = run_sweep(plan, make_backend("local", jobs=2)) # or "ray" (backends.py)
    write_report(Path("sweeps/cpu-cross"), Path("report"))  # curves and tables (report.py)

A cell is one stage (collect, pretrain, embed-goal, eval-alignment, train-rl) run on
one resolved config; its ID hashes that config and its dependencies' IDs (ids.py),
so shared work (one pretraining for several RL seeds) runs once, and a rerun skips
finished cells and resumes interrupted ones from their checkpoints.
"""

from xirl_core.sweep.backends import BACKENDS, LocalBackend, RayBackend, make_backend
from xirl_core.sweep.cells import STAGES, execute_cell
from xirl_core.sweep.grid import Grid, load_grid
from xirl_core.sweep.plan import Cell, Plan, build_plan, read_plan, write_plan
from xirl_core.sweep.report import sweep_results, write_report
from xirl_core.sweep.runner import CellEvent, SweepResult, run_sweep

__all__ = [
    "BACKENDS",
    "STAGES",
    "Cell",
    "CellEvent",
    "Grid",
    "LocalBackend",
    "Plan",
    "RayBackend",
    "SweepResult",
    "build_plan",
    "execute_cell",
    "load_grid",
    "make_backend",
    "read_plan",
    "run_sweep",
    "sweep_results",
    "write_plan",
    "write_report",
]
