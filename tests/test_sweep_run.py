"""Running sweeps: the tiny grid end to end on the local backend (with one cell
interrupted beforehand), a rerun that executes nothing, a failing cell that stops only
its dependants, and the Ray backend giving the local backend's results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.io import read_jsonl
from xirl_core.pretrain import pretrain
from xirl_core.sweep import build_plan, load_grid, read_plan

pytestmark = pytest.mark.slow  # whole sweeps of the tiny grid, locally and on Ray

TINY = Path(__file__).resolve().parent / "grids" / "tiny.yaml"
TIMING_KEYS = {"time_s", "train/s_per_iter", "train/data_share", "wall_time"}


def sweep(*args: str):
    return CliRunner().invoke(app, ["sweep", *args])


def files(root: Path) -> dict[str, float]:
    """Relative path -> mtime of every file but the plan (rewritten by every run)."""
    return {
        str(p.relative_to(root)): p.stat().st_mtime_ns
        for p in root.rglob("*")
        if p.is_file() and p.name != "sweep.json"
    }


def semantic(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in records]


def cell_of(plan, stage: str, name: str | None = None):
    return next(c for c in plan.of_stage(stage) if name is None or c.name == name)


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The tiny grid run locally, its pretraining interrupted at iteration 2 of 4
    beforehand (a run folder with a checkpoint and no done record)."""
    out = tmp_path_factory.mktemp("sweep") / "tiny"
    plan = build_plan(load_grid(TINY), out)
    encoder = cell_of(plan, "pretrain")
    settings = json.loads(json.dumps(encoder.config))
    settings["train"]["max_iters"] = 2
    first_half = PretrainConfig.model_validate(settings)
    collect = cell_of(plan, "collect")
    # The dataset it reads comes from the collect cell: run that cell first, here.
    from xirl_core.config.collect import CollectConfig
    from xirl_core.data import collect_dataset

    collect_dataset(CollectConfig.model_validate(collect.config))
    pretrain(first_half, out / encoder.path)
    status = plan.status()
    assert status[encoder.id] == status[collect.id] == "partial"  # no done records yet
    result = sweep(str(TINY), "-o", str(out), "--jobs", "2")
    return out, result


def test_every_cell_runs_once_and_the_interrupted_one_resumes(local_sweep):
    out, result = local_sweep
    assert result.exit_code == 0, result.output
    plan = read_plan(out)
    assert len(plan.cells) == 8 and plan.status() == {c.id: "done" for c in plan}
    encoder = cell_of(plan, "pretrain")
    log = (out / encoder.log).read_text()
    assert "resuming" in log and "at iteration 2" in log  # continued, not restarted
    records = read_jsonl(out / encoder.path / "metrics.jsonl")
    train_iters = [r["iter"] for r in records if "train/loss" in r]
    assert train_iters == [2, 4]  # nothing logged twice
    assert len(list((out / "logs" / "pretrain").iterdir())) == 1  # one pretraining for both seeds
    for cell in plan.of_stage("train-rl"):
        evals = [r for r in read_jsonl(out / cell.path / "metrics.jsonl") if "eval/success" in r]
        assert [r["step"] for r in evals] == [32, 64]
        record = json.loads((out / cell.record).read_text())
        assert record["status"] == "done" and record["summary"]["step"] == 64
    goal = cell_of(plan, "embed-goal")
    assert (out / goal.path / "goal.npy").is_file() and (out / goal.path / "reward.json").is_file()
    alignment = json.loads((out / cell_of(plan, "eval-alignment").path).read_text())
    assert alignment["holdout"] == "longstick" and alignment["has_reward"] is True
    assert "done" in result.stderr and "8 cells, 8 to run" in result.stderr


def test_a_rerun_executes_nothing(local_sweep):
    out, _ = local_sweep
    before = files(out)
    result = sweep(str(TINY), "-o", str(out), "--jobs", "2")
    assert result.exit_code == 0, result.output
    assert "8 cells, 0 to run" in result.stderr
    assert files(out) == before  # no file written, no log appended
    dry = sweep(str(TINY), "-o", str(out), "--dry-run")
    assert "total: 8 cells, 8 done, 0 partial, 0 todo" in dry.stdout


def test_report_of_the_sweep(local_sweep, tmp_path):
    out, _ = local_sweep
    result = CliRunner().invoke(app, ["report", str(out), "-o", str(tmp_path / "report")])
    assert result.exit_code == 0, result.output
    rows = (tmp_path / "report" / "results.csv").read_text().splitlines()
    assert [r.split(",")[:4] for r in rows[1:]] == [
        ["longstick", "tcc", "tcc", "2"],
        ["longstick", "env", "env", "2"],
    ]
    for name in ("curves.png", "curves.pdf", "results.md"):
        assert (tmp_path / "report" / name).stat().st_size > 200


def test_a_failing_cell_skips_its_dependants_only(local_sweep, tmp_path):
    out, _ = local_sweep
    dataset = out / cell_of(read_plan(out), "collect").path
    data = yaml.safe_load(TINY.read_text())
    del data["stages"]["collect"]
    data["data"] = str(dataset)
    data["axes"]["seeds"] = [0]
    # Valid settings, but the dataset holds no shortstick demos: fails when it runs.
    data["stages"]["pretrain"]["set"].append("data.embodiments=shortstick")
    grid = tmp_path / "bad.yaml"
    grid.write_text(yaml.safe_dump(data))
    result = sweep(str(grid), "-o", str(tmp_path / "bad"), "--jobs", "2")
    assert result.exit_code == 1
    plan = read_plan(tmp_path / "bad")
    encoder = cell_of(plan, "pretrain")
    log = tmp_path / "bad" / encoder.log
    assert (
        f"failed: pretrain {encoder.label}: DatasetError: embodiment 'shortstick' not found"
        in result.stdout
    )
    assert f"(log: {log})" in result.stdout and "Traceback" in log.read_text()
    skipped = [line for line in result.stdout.splitlines() if line.startswith("skipped:")]
    assert len(skipped) == 3  # embed-goal, eval-alignment, the tcc RL run
    env = cell_of(plan, "train-rl", "env-longstick-s0")
    assert json.loads((tmp_path / "bad" / env.record).read_text())["status"] == "done"


def test_ray_backend_gives_the_local_results(local_sweep, tmp_path):
    ray = pytest.importorskip("ray", reason="the ray extra: pip install -e '.[test,ray]'")
    out, _ = local_sweep
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        result = sweep(str(TINY), "-o", str(tmp_path / "ray"), "--backend", "ray")
    finally:
        ray.shutdown()
    assert result.exit_code == 0, result.output
    local, remote = read_plan(out), read_plan(tmp_path / "ray")
    assert [c.id for c in local] == [c.id for c in remote]
    for a, b in zip(local, remote, strict=True):
        if a.stage == "train-rl":
            ra = read_jsonl(out / a.path / "metrics.jsonl")
            rb = read_jsonl(tmp_path / "ray" / b.path / "metrics.jsonl")
            assert semantic(ra) == semantic(rb), a.name
        if a.stage == "pretrain":  # resumed locally, uninterrupted on Ray: the same run
            ra = read_jsonl(out / a.path / "metrics.jsonl")
            rb = read_jsonl(tmp_path / "ray" / b.path / "metrics.jsonl")
            assert semantic(ra) == semantic(rb)
            goal_a = np.load(out / a.path / "goal.npy")
            assert np.array_equal(goal_a, np.load(tmp_path / "ray" / b.path / "goal.npy"))
