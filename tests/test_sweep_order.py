"""The order in which a sweep starts its cells: dependencies first, and of the cells
ready at once the latest stage first, so whole chains (an encoder, its goal, its RL
seeds) finish before the next encoder starts; and ``--only``, a slice of the grid with
what it needs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.errors import XirlError
from xirl_core.sweep import build_plan, load_grid
from xirl_core.sweep.backends import local_slots
from xirl_core.sweep.grid import Resources
from xirl_core.sweep.runner import run_sweep

TINY = Path(__file__).resolve().parent / "grids" / "tiny.yaml"


class RecordingBackend:
    """Runs nothing: every submitted cell finishes at the next wait, one at a time."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self.started: list[str] = []
        self.queue: list[str] = []
        self.beside: dict[str, set[str]] = {}  # cell -> the cells running when it started

    def capacity(self) -> int:
        return self.jobs

    def slots(self, resources) -> int:
        return local_slots(resources, self.jobs)  # the local backend's rule

    def submit(self, task, resources):
        self.beside[task["id"]] = set(self.queue)
        self.started.append(task["id"])
        self.queue.append(task["id"])
        return task["id"]

    def wait(self, handles):
        first = next(h for h in self.queue if h in handles)
        self.queue.remove(first)
        return [(first, {"id": first, "status": "done", "seconds": 0.0})]

    def close(self, abandon: bool = False) -> None:
        pass


def test_ready_cells_of_later_stages_start_first(tmp_path):
    plan, _ = plan_of(tmp_path, ["tcc", "tcn", "env"])
    backend = RecordingBackend(jobs=1)
    result = run_sweep(plan, backend)
    assert result.ok
    order = [plan.by_id[i] for i in backend.started]
    assert len(order) == len(list(plan))  # every cell once
    labels = [f"{c.stage}:{c.name}" for c in order]
    position = {label: i for i, label in enumerate(labels)}
    for cell in order:  # dependencies first
        assert all(position[f"{plan.by_id[d].stage}:{plan.by_id[d].name}"] < position[
            f"{cell.stage}:{cell.name}"] for d in cell.deps)  # fmt: skip
    stages = [c.stage for c in order]
    # env's RL needs nothing: it goes before the dataset is even collected
    assert stages[:2] == ["train-rl", "train-rl"] and stages[2] == "collect"
    # tcc's whole chain (goal, both RL seeds, alignment) before tcn's encoder starts
    tcn_pretrain = next(i for i, c in enumerate(order) if c.stage == "pretrain" and "tcn" in c.name)
    tcc_chain = [i for i, c in enumerate(order) if c.stage != "collect" and "tcc" in c.name]
    assert len(tcc_chain) == 5 and max(tcc_chain) < tcn_pretrain
    tcc_stages = [order[i].stage for i in tcc_chain]
    assert tcc_stages == ["pretrain", "embed-goal", "train-rl", "train-rl", "eval-alignment"]


def test_interrupted_cells_resume_before_untouched_ones_of_their_stage(tmp_path):
    plan, _ = plan_of(tmp_path, ["env"])
    seeds = [c for c in plan if c.stage == "train-rl"]
    assert [c.name for c in seeds] == ["env-longstick-s0", "env-longstick-s1"]
    backend = RecordingBackend(jobs=1)
    assert run_sweep(plan, backend).ok
    rl = {c.id for c in seeds}
    # plan order while nothing began
    assert [i for i in backend.started if i in rl] == [seeds[0].id, seeds[1].id]
    (tmp_path / "again").mkdir()
    fresh, _ = plan_of(tmp_path / "again", ["env"])
    assert [c.id for c in fresh if c.stage == "train-rl"] == [c.id for c in seeds]
    later = fresh.abs(seeds[1].path)
    later.mkdir(parents=True)
    (later / "config.yaml").write_text("{}\n")  # what an RL run writes first: it began
    assert fresh.status()[seeds[1].id] == "partial"
    backend = RecordingBackend(jobs=1)
    assert run_sweep(fresh, backend).ok
    assert [i for i in backend.started if i in rl] == [seeds[1].id, seeds[0].id]


def plan_of(tmp_path, algorithms):
    grid = yaml.safe_load(TINY.read_text())
    grid["axes"]["algorithms"] = algorithms
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    return build_plan(load_grid(path), tmp_path / "sweep"), path


def test_only_runs_the_matching_cells_and_what_they_need(tmp_path):
    plan, _ = plan_of(tmp_path, ["tcc", "env"])
    part = plan.select(["tcc-longstick-s0"])
    assert [(c.stage, c.name) for c in part] == [
        ("collect", plan.of_stage("collect")[0].name),
        ("pretrain", "tcc-holdout-longstick"),
        ("embed-goal", "tcc-holdout-longstick"),
        ("train-rl", "tcc-longstick-s0"),
    ]
    assert {c.name for c in plan.select(["env-*"])} == {"env-longstick-s0", "env-longstick-s1"}
    backend = RecordingBackend(jobs=2)
    result = run_sweep(plan, backend, only=part)
    assert result.ok and set(backend.started) == {c.id for c in part}
    assert result.counts()["train-rl"] == {"done": 1}  # the slice's cells only
    written = json.loads((plan.out / "sweep.json").read_text())
    assert len(written["cells"]) == len(plan.cells)  # the report still sees the whole grid


def test_only_a_pattern_that_matches_nothing_is_one_error_line(tmp_path):
    plan, grid = plan_of(tmp_path, ["tcc", "env"])
    with pytest.raises(XirlError, match=r"--only 'tcn-\*' matches no cell of the grid"):
        plan.select(["tcc-*", "tcn-*"])
    result = CliRunner().invoke(
        app, ["sweep", str(grid), "-o", str(tmp_path / "s"), "--only", "tcn-*", "--dry-run"]
    )
    assert result.exit_code != 0
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "cell names look like 'tcc-longstick-s0'" in errors[0]
    shown = CliRunner().invoke(
        app, ["sweep", str(grid), "-o", str(tmp_path / "s"), "--only", "env-*", "--dry-run"]
    )
    assert shown.exit_code == 0
    assert "total: 2 cells" in shown.output and "tcc-holdout" not in shown.output


def test_a_cell_takes_its_stages_cpus_in_local_slots(tmp_path):
    slots = [local_slots(Resources(cpus=c), jobs=4) for c in (0, 1, 1.5, 9)]
    assert slots == [1, 1, 2, 4]  # rounded up, at least one, at most --jobs
    grid = yaml.safe_load(TINY.read_text())
    grid["stages"]["collect"]["resources"] = {"cpus": 2}
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    plan = build_plan(load_grid(path), tmp_path / "sweep")
    backend = RecordingBackend(jobs=2)
    assert run_sweep(plan, backend).ok
    collect = plan.of_stage("collect")[0].id
    order = backend.started
    # collect needs both slots: with nothing running it goes first, before env's two RL
    # cells (which need nothing and would else take the slots first), and nothing starts
    # beside it
    assert order.index(collect) == 0 and backend.beside[collect] == set()
    assert collect not in backend.beside[order[1]]
    assert [plan.by_id[i].stage for i in order[1:3]] == ["train-rl", "train-rl"]
    # with one-slot stages, two cells run side by side
    assert any(len(running) == 1 for running in backend.beside.values())
