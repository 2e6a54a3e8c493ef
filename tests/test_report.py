"""``xirl report``: curves and tables of a sweep, checked on hand-made metrics files."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.errors import RunError
from xirl_core.sweep import build_plan, load_grid, read_plan, write_plan, write_report

GRID = {
    "name": "hand-made",
    "setting": "cross",
    "data": "unused-dataset",  # nothing runs: the metrics are written by hand
    "axes": {
        "algorithms": ["tcc", "env"],
        "embodiments": ["longstick", "gripper"],
        "seeds": [0, 1, 2],
        "presets": ["cpu"],
    },
    "stages": {"pretrain": {}, "embed-goal": {}, "eval-alignment": {}, "train-rl": {}},
}
# (algorithm, embodiment) -> success per seed at steps 5000, 10000, ...; None: no run yet
SUCCESS = {
    ("tcc", "longstick"): [[0.2, 0.6, 0.9], [0.4, 0.8, 1.0], [0.0, 0.4, 0.8]],
    ("env", "longstick"): [[0.0, 0.1, 0.2]] * 3,
    ("tcc", "gripper"): [[0.5, 0.5], [0.7, 0.9], None],
    ("env", "gripper"): [[0.1, 0.3, 0.7], [0.3, 0.5], [0.2, 0.4, 0.9]],  # seed 1 still running
}


def write_metrics(folder: Path, successes: list[float]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    lines = [{"step": 1000, "wall_time": 1.0, "train/critic_loss": 0.3}]
    for i, value in enumerate(successes):
        lines.append({"step": 5000 * (i + 1), "eval/success": value, "eval/return": 100 * value})
    (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))


@pytest.fixture
def sweep_dir(tmp_path):
    grid_path = tmp_path / "grid.yaml"
    grid_path.write_text(yaml.safe_dump(GRID))
    plan = build_plan(load_grid(grid_path), tmp_path / "sweep")
    write_plan(plan)
    for cell in plan.of_stage("train-rl"):
        values = SUCCESS[(cell.axes["algorithm"], cell.axes["embodiment"])][cell.axes["seed"]]
        if values is not None:
            write_metrics(plan.out / cell.path, values)
    for cell in plan.of_stage("eval-alignment"):
        if cell.axes["embodiment"] == "longstick":  # gripper: from the pretraining's metrics
            report = {"embodiments": {"longstick": {"cross": {"kendall_tau": 0.75},
                                                    "within": {"kendall_tau": 0.9}}}}  # fmt: skip
            path = plan.out / cell.path
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(report))
    for cell in plan.of_stage("pretrain"):
        if cell.axes["embodiment"] == "gripper":
            records = [{"iter": 0, "valid/tau_cross/gripper": 0.3},
                       {"iter": 9, "train/loss": 0.1},
                       {"iter": 10, "valid/tau_cross/gripper": 0.6}]  # fmt: skip
            (plan.out / cell.path).mkdir(parents=True)
            (plan.out / cell.path / "metrics.jsonl").write_text(
                "".join(json.dumps(r) + "\n" for r in records)
            )
            (plan.out / cell.record).parent.mkdir(parents=True, exist_ok=True)
            (plan.out / cell.record).write_text(json.dumps({"id": cell.id, "status": "done"}))
    return plan.out


def rows_of(path: Path) -> dict[tuple[str, str], dict[str, str]]:
    with open(path, newline="") as f:
        return {(r["embodiment"], r["algorithm"]): r for r in csv.DictReader(f)}


def test_report_tables_and_figures(sweep_dir, tmp_path):
    out = tmp_path / "report"
    result = CliRunner().invoke(app, ["report", str(sweep_dir), "-o", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("curves.png", "curves.pdf", "results.md", "results.csv", "per_seed.md",
                 "per_seed.csv"):  # fmt: skip
        assert (out / name).stat().st_size > 200 and f"wrote {out / name}" in result.stdout
    assert "| tcc s0 |" not in result.stdout  # the results table only
    rows = rows_of(out / "results.csv")
    assert list(rows) == [("longstick", "tcc"), ("longstick", "env"), ("gripper", "tcc"),
                          ("gripper", "env")]  # fmt: skip
    tcc = rows[("longstick", "tcc")]
    assert tcc["seeds"] == "3" and tcc["final_step"] == "15000"
    assert float(tcc["final_success_mean"]) == pytest.approx(0.9, abs=1e-4)
    assert float(tcc["final_success_std"]) == pytest.approx(0.0816, abs=1e-4)
    assert float(tcc["final_return_mean"]) == pytest.approx(90.0)  # at the same step
    assert float(tcc["final_return_std"]) == pytest.approx(8.165, abs=1e-3)
    assert tcc["steps_to_50"] == "10000" and tcc["steps_to_80"] == "15000"
    assert float(tcc["kendall_tau"]) == 0.75  # the eval-alignment cell's cross tau
    env = rows[("longstick", "env")]
    assert env["steps_to_50"] == env["steps_to_80"] == "not reached"
    assert env["kendall_tau"] == ""  # the env reward has no encoder
    gripper = rows[("gripper", "tcc")]
    assert (gripper["seeds"], gripper["seeds_planned"]) == ("2", "3")
    assert float(gripper["final_success_mean"]) == pytest.approx(0.7)
    assert gripper["steps_to_50"] == "5000" and gripper["steps_to_80"] == "not reached"
    assert float(gripper["kendall_tau"]) == 0.6  # the pretraining's last valid record
    # A seed with fewer evaluations cuts the line at the last step all seeds reached.
    slow = rows[("gripper", "env")]
    assert slow["final_step"] == "10000"
    assert float(slow["final_success_mean"]) == pytest.approx(0.4)
    assert float(slow["final_return_mean"]) == pytest.approx(40.0)  # 10k, not a seed's 15k
    assert slow["steps_to_50"] == "not reached"
    markdown = (out / "results.md").read_text()
    row = "| gripper | tcc | 2 of 3 | 0.700 ± 0.200 | 70.0 ± 20.0 | 10,000 | 5,000 | not reached |"
    assert row + " 0.600 |" in markdown
    assert "![learning curves](curves.png)" in markdown


def test_report_per_seed_tables_hold_every_run_and_its_own_steps(sweep_dir, tmp_path):
    write_report(sweep_dir, tmp_path / "r")
    markdown = (tmp_path / "r" / "per_seed.md").read_text()
    assert "## longstick" in markdown and "## gripper" in markdown
    assert "| run | 5k | 10k | 15k |" in markdown
    assert "| tcc s1 | 0.40 | 0.80 | 1.00 |" in markdown
    assert "| env s1 | 0.30 | 0.50 | - |" in markdown  # still running
    assert "tcc s2" not in markdown.split("## gripper")[1]  # not started
    with open(tmp_path / "r" / "per_seed.csv", newline="") as f:
        lines = list(csv.DictReader(f))
    assert len(lines) == 9 + 9 + 4 + 8  # every evaluation of every run
    assert lines[3] == {"embodiment": "longstick", "algorithm": "tcc", "label": "tcc",
                        "seed": "1", "step": "5000", "success": "0.4000"}  # fmt: skip


@pytest.mark.parametrize(
    ("evaluations", "expected"),
    [(3, [1, 2, 3]), (10, list(range(1, 11))), (15, [1, 3, 5, 7, 9, 11, 13, 15]),
     (100, list(range(10, 101, 10)))],
)  # fmt: skip
def test_per_seed_columns_are_at_most_ten_even_steps_ending_at_the_last(evaluations, expected):
    from xirl_core.sweep.report import _columns

    steps = [5000 * i for i in range(1, evaluations + 1)]
    assert _columns(steps) == [5000 * i for i in expected]


def test_report_gives_no_tau_for_a_pretraining_still_running(sweep_dir, tmp_path):
    plan = read_plan(sweep_dir)
    for cell in plan.of_stage("pretrain"):
        if cell.axes["embodiment"] == "gripper":
            (plan.out / cell.record).unlink()  # its metrics stay: a run in progress
    write_report(sweep_dir, tmp_path / "r")
    rows = rows_of(tmp_path / "r" / "results.csv")
    assert rows[("gripper", "tcc")]["kendall_tau"] == ""
    assert float(rows[("longstick", "tcc")]["kendall_tau"]) == 0.75


def test_report_refuses_a_sweep_without_results(sweep_dir, tmp_path):
    for metrics in (sweep_dir / "rl").glob("*/metrics.jsonl"):
        metrics.unlink()
    for cell in read_plan(sweep_dir).of_stage("eval-alignment"):
        (sweep_dir / cell.path).unlink(missing_ok=True)
    with pytest.raises(RunError, match="has an evaluation yet"):
        write_report(sweep_dir, tmp_path / "r")
    result = CliRunner().invoke(app, ["report", str(tmp_path), "-o", str(tmp_path / "r")])
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.exit_code == 1 and len(errors) == 1 and "no sweep.json" in errors[0]
    assert not (tmp_path / "r").exists()


def test_report_figure_has_a_readable_title_and_one_legend(sweep_dir, tmp_path, monkeypatch):
    import xirl_core.viz.learning_curves as lc

    drawn = []

    def keep(*args, **kwargs):
        drawn.append(real(*args, **kwargs))
        return drawn[-1]

    real = lc.curves_figure
    monkeypatch.setattr(lc, "curves_figure", keep)
    write_report(sweep_dir, tmp_path / "r")
    (fig,) = drawn
    assert fig.get_suptitle().replace("\n", " ") == (
        "Cross-embodiment RL: eval success on each body held out from pretraining "
        "(sweep hand-made, cpu preset)"
    )
    assert [ax.get_title() for ax in fig.axes] == ["held-out longstick", "held-out gripper"]
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    # gripper's tcc has 2 seeds, the rest 3: the counts go beside the names
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["tcc (2-3 seeds)", "env (3 seeds)"]


def _scene_entry(margin: float, optimum: float | None = None) -> dict:
    entry = {"optimum_margin": optimum} if optimum is not None else {}  # older reports: none
    return {
        **entry,
        "finish_margin": margin,
        "worst_finished": {"name": "3 in, robot aside", "reward": -0.2},
        "best_unfinished": {"name": "2 in, robot parked in the goal zone", "reward": -0.2 - margin},
        "scenes": [],
    }


def test_report_of_encoders_only_gives_their_tau_and_finish_margins(sweep_dir, tmp_path):
    """A sweep whose RL has not run reports its encoders: tau and the scene check."""
    for metrics in (sweep_dir / "rl").glob("*/metrics.jsonl"):
        metrics.unlink()
    plan = read_plan(sweep_dir)
    for cell in plan.of_stage("eval-alignment"):
        emb = cell.axes["embodiment"]
        report = {
            "holdout": emb,
            "embodiments": {emb: {"cross": {"kendall_tau": 0.8 if emb == "longstick" else 0.5}}},
            "scenes": {"longstick": _scene_entry(0.1), "gripper": _scene_entry(-0.05, 0.02)},
        }
        (sweep_dir / cell.path).parent.mkdir(parents=True, exist_ok=True)
        (sweep_dir / cell.path).write_text(json.dumps(report))
    written = write_report(sweep_dir, tmp_path / "r")
    assert [p.name for p in written] == ["encoders.md", "encoders.csv"]
    markdown = (tmp_path / "r" / "encoders.md").read_text()
    assert "| tcc | longstick | 0.800 | **+0.100** | -0.050 | - |" in markdown  # no scenes
    assert (
        "| tcc | gripper | 0.500 | +0.100 | **-0.050** | +0.020 | 3 in, robot aside vs 2 in, "
        "robot parked" in markdown
    )
    with open(tmp_path / "r" / "encoders.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["finish_margin"] for r in rows} == {"0.1000", "-0.0500"}


def test_the_optimum_margin_of_an_older_report_comes_from_its_scenes():
    from xirl_core.sweep.report import _optimum_margin

    scenes = [
        {"finished": True, "reward": -0.3},
        {"finished": True, "reward": -0.1},
        {"finished": False, "reward": -0.15},
        {"finished": False, "reward": -0.5},
    ]
    assert _optimum_margin({"scenes": scenes}) == pytest.approx(0.05)
    assert _optimum_margin({"optimum_margin": 0.2, "scenes": scenes}) == 0.2
    assert _optimum_margin({"scenes": []}) is None
