"""Sweep plans: stable IDs, shared cells, the paper grids' sizes, and one-line errors for
bad grid files (nothing runs in this file)."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.algos import ALGORITHMS
from xirl_core.config.rl import PAPER_STEPS
from xirl_core.errors import XirlError
from xirl_core.sweep import build_plan, load_grid

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "grids" / "tiny.yaml"
GRIDS = ROOT / "experiments" / "grids"


def grid_file(tmp_path: Path, edit=None, name: str = "grid.yaml") -> Path:
    """The tiny grid, changed by ``edit(data)``, written to ``tmp_path / name``."""
    data = yaml.safe_load(TINY.read_text())
    if edit is not None:
        edit(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def ids(plan) -> dict[tuple, str]:
    """(stage, sorted axes) -> cell ID."""
    return {(c.stage, tuple(sorted(c.axes.items()))): c.id for c in plan}


def test_ids_are_stable_and_do_not_depend_on_axis_order_or_folder(tmp_path):
    first = build_plan(load_grid(TINY), tmp_path / "a")
    again = build_plan(load_grid(TINY), tmp_path / "b")

    def shuffle(data):
        data["axes"]["algorithms"].reverse()
        data["axes"]["seeds"].reverse()
        for stage in data["stages"].values():
            stage.get("set", []).reverse()  # keys are distinct: order changes nothing

    reordered = build_plan(load_grid(grid_file(tmp_path, shuffle)), tmp_path / "c")
    assert ids(first) == ids(again) == ids(reordered)
    assert len({c.id for c in first}) == len(first.cells) == 8
    assert all(len(c.id) == 64 for c in first)
    rl = {c.name: c for c in first.of_stage("train-rl")}
    assert rl["tcc-longstick-s0"].path == f"rl/tcc-longstick-s0-{rl['tcc-longstick-s0'].id[:8]}"


def test_one_pretraining_serves_every_seed_and_env_rewards_need_none(tmp_path):
    plan = build_plan(load_grid(TINY), tmp_path)
    (collect,) = plan.of_stage("collect")
    (encoder,) = plan.of_stage("pretrain")
    (goal,) = plan.of_stage("embed-goal")
    (evaluation,) = plan.of_stage("eval-alignment")
    assert encoder.deps == (collect.id,) and goal.deps == (encoder.id,)
    assert evaluation.deps == (goal.id,)
    assert encoder.path == f"pretrain/tcc-holdout-longstick-{encoder.id[:8]}"
    assert encoder.config["data"]["holdout"] == "longstick"
    assert encoder.config["data"]["root"] == str(plan.out / collect.path)
    rl = {c.name: c for c in plan.of_stage("train-rl")}
    assert set(rl) == {"tcc-longstick-s0", "tcc-longstick-s1", "env-longstick-s0",
                       "env-longstick-s1"}  # fmt: skip
    for seed in (0, 1):
        tcc = rl[f"tcc-longstick-s{seed}"]
        assert tcc.deps == (goal.id,) and tcc.config["seed"] == seed
        assert tcc.config["reward"] == "learned"
        assert tcc.config["reward_run"] == str(plan.out / encoder.path)
        assert rl[f"env-longstick-s{seed}"].deps == ()
        assert rl[f"env-longstick-s{seed}"].config["reward"] == "env"


def test_ids_follow_what_a_cell_computes_not_how_it_runs(tmp_path):
    base = ids(build_plan(load_grid(TINY), tmp_path))

    def with_sets(stage, *sets):
        def edit(data):
            data["stages"][stage]["set"] += list(sets)

        return ids(build_plan(load_grid(grid_file(tmp_path, edit)), tmp_path))

    # Threads, logging cadence and device change how a run goes: same cells.
    assert with_sets("pretrain", "train.num_threads=2", "train.log_every=1") == base
    assert with_sets("train-rl", "torch_threads=2", "log_every=8") == base
    # More iterations make another encoder: its cell and every cell using it change.
    longer = with_sets("pretrain", "train.max_iters=6")
    changed = {key[0] for key in base if longer[key] != base[key]}
    assert changed == {"pretrain", "embed-goal", "eval-alignment", "train-rl"}
    env_keys = [k for k in base if k[0] == "train-rl" and ("algorithm", "env") in k[1]]
    assert env_keys and all(longer[k] == base[k] for k in env_keys)
    # More RL steps: other RL runs, same encoder.
    steps = with_sets("train-rl", "steps=128")
    assert {k[0] for k in base if steps[k] != base[k]} == {"train-rl"}


def test_variants_share_the_cells_they_do_not_change(tmp_path):
    def edit(data):
        data["axes"]["variants"] = {"a": {}, "lr": {"train-rl": ["sac.lr=1e-3"]}}

    plan = build_plan(load_grid(grid_file(tmp_path, edit)), tmp_path)
    assert len(plan.of_stage("pretrain")) == 1 and len(plan.of_stage("train-rl")) == 8
    lrs = {c.config["sac"]["lr"] for c in plan.of_stage("train-rl")}
    assert lrs == {3e-4, 1e-3}


def test_a_variant_of_the_demos_gets_its_own_dataset_and_encoder(tmp_path):
    def edit(data):
        data["axes"]["variants"] = {"a": {}, "more": {"collect": ["num_demos=7"]}}

    plan = build_plan(load_grid(grid_file(tmp_path, edit)), tmp_path)
    base = build_plan(load_grid(TINY), tmp_path)
    collects = {c.config["num_demos"]: c for c in plan.of_stage("collect")}
    assert len(collects) == 2 and 7 in collects
    # The variant without collect settings keeps the grid's dataset cell (same ID).
    (plain,) = base.of_stage("collect")
    assert plain.id in {c.id for c in collects.values()}
    roots = {c.axes["variant"]: c.config["data"]["root"] for c in plan.of_stage("pretrain")}
    assert roots["more"] == str(plan.out / collects[7].path)
    assert roots["a"] == str(plan.out / plain.path)


def paper_counts(path: Path) -> tuple[int, int, int]:
    """(RL cells, trained encoders, untrained encoders) the grid file asks for."""
    axes = yaml.safe_load(path.read_text())["axes"]
    learned = [a for a in axes["algorithms"] if a in ALGORITHMS]
    trained = [a for a in learned if ALGORITHMS[a].trains]
    rl = len(axes["algorithms"]) * len(axes["embodiments"]) * len(axes["seeds"])
    n = len(axes["embodiments"])
    return rl, len(trained) * n, (len(learned) - len(trained)) * n


@pytest.mark.parametrize("name", ["paper-cross", "paper-same"])
def test_paper_grids_dry_run(name, tmp_path):
    path = GRIDS / f"{name}.yaml"
    rl, trained, untrained = paper_counts(path)
    assert (rl, trained, untrained) == (100, 16, 4)  # the paper's 5 algorithms, 4 bodies, 5 seeds
    result = CliRunner().invoke(app, ["sweep", str(path), "--dry-run", "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert f"pretrain: {trained} trainings + {untrained} untrained encoders" in result.stdout
    assert f"train-rl: {rl} cells (0 done, 0 partial, {rl} todo)" in result.stdout
    assert not any(tmp_path.iterdir())  # a dry run writes nothing
    plan = build_plan(load_grid(path), tmp_path)
    for cell in plan.of_stage("train-rl"):
        assert cell.config["steps"] == PAPER_STEPS[cell.axes["embodiment"]]
        assert cell.config["preset"] == "paper" and cell.config["eval_episodes"] == 50
    setting = "holdout" if name == "paper-cross" else "embodiments"
    assert all(c.config["data"][setting] for c in plan.of_stage("pretrain"))
    untrained_cells = [c for c in plan.of_stage("pretrain") if not c.trains]
    assert all(c.config["train"]["max_iters"] == 0 for c in untrained_cells)


def test_cpu_grid_dry_run_lists_every_cell(tmp_path):
    result = CliRunner().invoke(
        app, ["sweep", str(GRIDS / "cpu-cross.yaml"), "--dry-run", "-o", str(tmp_path)]
    )
    assert result.exit_code == 0, result.output
    assert "train-rl: 12 cells" in result.stdout and "pretrain: 2 cells" in result.stdout
    assert "tcc-holdout-mediumstick-" in result.stdout


def _set(path: str, value):
    def edit(data):
        *head, last = path.split(".")
        node = data
        for key in head:
            node = node[key]
        node[last] = value

    return edit


def _drop(*stages: str):
    def edit(data):
        for stage in stages:
            data["stages"].pop(stage)

    return edit


@pytest.mark.parametrize(
    "edit, message",
    [
        (_set("colour", 1), "unknown key 'colour'; keys at the top level: name, setting"),
        (_set("stages.pretrian", {}), "unknown key 'stages.pretrian'; keys at stages: collect"),
        (_set("axes.algorithms", ["tcc", "tcx"]), "axes.algorithms[1]: unknown algorithm 'tcx'"),
        (_set("axes.embodiments", ["arm"]), "axes.embodiments[0]: unknown embodiment 'arm'"),
        (_drop("embed-goal"), "stages.eval-alignment needs stages.embed-goal"),
        (
            _drop("embed-goal", "eval-alignment"),
            "stages.train-rl needs stages.embed-goal (learned rewards: tcc)",
        ),
        (_drop("collect"), "stages.pretrain needs its dataset"),
        (_set("stages.pretrain.set", ["train.speed=2"]), "unknown setting 'train.speed'"),
        (_set("stages.train-rl.set", ["steps=-5"]), "stages.train-rl: invalid steps -5"),
        (_set("axes.embodiments", ["shortstick"]), "axes.embodiments: shortstick not collected"),
    ],
)
def test_bad_grids_fail_with_one_line_naming_the_key(tmp_path, edit, message):
    path = grid_file(tmp_path, edit)
    out = tmp_path / "sweep"
    result = CliRunner().invoke(app, ["sweep", str(path), "-o", str(out)])
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.exit_code == 1 and len(errors) == 1, result.output
    assert message in errors[0]
    assert not out.exists()


def test_missing_grid_file_and_unknown_backend(tmp_path):
    with pytest.raises(XirlError, match="grid file not found"):
        load_grid(tmp_path / "nope.yaml")
    result = CliRunner().invoke(
        app, ["sweep", str(TINY), "-o", str(tmp_path / "s"), "--backend", "slurm"]
    )
    assert result.exit_code == 1 and "unknown backend 'slurm'; known: local, ray" in result.stderr


def test_jobs_below_one_is_refused(tmp_path):
    out = tmp_path / "s"
    result = CliRunner().invoke(app, ["sweep", str(TINY), "-o", str(out), "--jobs", "0"])
    assert result.exit_code == 1
    assert result.stderr == "error: --jobs must be at least 1, got 0\n"
    assert not out.exists()


def test_a_ray_address_where_nothing_listens_is_one_line(tmp_path):
    pytest.importorskip("ray", reason="the ray extra: pip install -e '.[test,ray]'")
    with socket.socket() as probe:  # a port that was free a moment ago: nothing listens
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"127.0.0.1:{port}"
    args = ["sweep", str(TINY), "-o", str(tmp_path / "s"), "--backend", "ray"]
    result = CliRunner().invoke(app, [*args, "--ray-address", address])
    assert result.exit_code == 1
    assert result.stderr.startswith(f"error: cannot reach the Ray cluster at {address}: ")
    assert result.stderr.count("\n") == 1


def test_one_driver_per_sweep_folder(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    out = tmp_path / "sweep"
    out.mkdir()
    with open(out / ".sweep.lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        result = CliRunner().invoke(app, ["sweep", str(TINY), "-o", str(out)])
    assert result.exit_code == 1
    assert result.stderr.startswith(f"error: another xirl sweep is running in {out}")
    assert result.stderr.count("\n") == 1  # refused before the sweep is announced
    assert not (out / "sweep.json").exists()
