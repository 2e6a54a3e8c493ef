"""The grids of experiments/grids: every one plans, and the grids that replaced the
experiment scripts (first_light.py, pretrain_quality.py's and rl_cross_embodiment.py's
runs) plan what those scripts ran. The last test runs the first-light grid end to end
at the tiny grid's sizes, its untrained control and built-in rewards included."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.sweep import build_plan, load_grid, read_plan

ROOT = Path(__file__).resolve().parents[1]
GRIDS = ROOT / "experiments" / "grids"
TINY = ROOT / "tests" / "grids" / "tiny.yaml"


def plan_of(name: str, out: Path):
    return build_plan(load_grid(GRIDS / f"{name}.yaml"), out)


@pytest.mark.parametrize("path", sorted(GRIDS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_experiment_grid_plans(path, tmp_path):
    plan = build_plan(load_grid(path), tmp_path)
    assert plan.cells and not any(tmp_path.iterdir())


def test_first_light_grid_plans_what_the_first_light_script_ran(tmp_path):
    plan = plan_of("first-light", tmp_path)
    (collect,) = plan.of_stage("collect")
    assert (collect.config["num_demos"], collect.config["image_size"]) == (150, 64)
    assert collect.config["valid_fraction"] == 0.1
    encoders = {c.axes["variant"]: c for c in plan.of_stage("pretrain")}
    assert {v: c.config["train"]["max_iters"] for v, c in encoders.items()} == {
        "trained": 4000,
        "untrained": 0,  # the script's write_untrained_run
    }
    for cell in encoders.values():
        assert cell.config["algo"] == "tcc" and cell.config["data"]["holdout"] == "mediumstick"
        assert cell.config["data"]["image_size"] == 64
        assert cell.config["train"]["num_threads"] == 1
    rl = plan.of_stage("train-rl")
    assert len(rl) == 12  # tcc, untrained, env, debris_height x 3 seeds
    # the script's RL_OVERRIDES over the cpu-small preset (then named cpu), 100k steps
    for cell in rl:
        c = cell.config
        assert (c["embodiment"], c["preset"], c["steps"]) == ("mediumstick", "cpu-small", 100_000)
        assert (c["updates_per_step"], c["seed_steps"], c["num_envs"]) == (0.5, 2000, 8)
        assert (c["eval_every"], c["eval_episodes"], c["torch_threads"]) == (5000, 20, 1)
        assert c["sac"]["hidden_sizes"] == [256, 256]
    runs = {(c.config["reward"], c.config.get("reward_run")) for c in rl}
    assert runs == {
        ("learned", str(tmp_path / encoders["trained"].path)),
        ("learned", str(tmp_path / encoders["untrained"].path)),
        ("env", None),
        ("debris_height", None),
    }


def test_quality_grid_plans_the_trained_untrained_and_fp32_encoder_of_every_body(tmp_path):
    plan = plan_of("quality", tmp_path)
    (collect,) = plan.of_stage("collect")
    assert (collect.config["num_demos"], collect.config["image_size"]) == (120, 96)
    found = {
        (c.axes["embodiment"], c.axes["variant"]): (
            c.config["train"]["max_iters"],
            c.config["train"]["precision"],
            c.config["train"]["eval_videos"],
        )
        for c in plan.of_stage("pretrain")
    }
    for body in ("gripper", "shortstick", "mediumstick", "longstick"):
        assert found.pop((body, "trained")) == (3000, "auto", 20)
        assert found.pop((body, "untrained")) == (0, "auto", 20)
        assert found.pop((body, "fp32")) == (3000, "fp32", 20)
    assert not found
    assert not plan.of_stage("train-rl")


def test_rl_science_grids_plan_the_runs_of_rl_cross_embodiment(tmp_path):
    main = plan_of("rl-science", tmp_path)
    steps = {"longstick": 75_000, "mediumstick": 250_000}
    encoders = {str(tmp_path / e.path): e for e in main.of_stage("pretrain")}
    shown = {}
    for cell in main.of_stage("train-rl"):
        c = cell.config
        assert (c["preset"], c["steps"]) == ("cpu-small", steps[c["embodiment"]])
        encoder = encoders.get(c.get("reward_run"))
        name = "env" if encoder is None else cell.axes["variant"]
        shown.setdefault((name, c["embodiment"]), set()).add(c["seed"])
        if encoder is not None:
            assert encoder.config["data"]["holdout"] == c["embodiment"]
            assert encoder.config["train"]["max_iters"] == (0 if name == "untrained" else 3000)
    assert shown == {
        (name, body): {0, 1, 2}
        for name in ("trained", "untrained", "env")
        for body in ("longstick", "mediumstick")
    }
    # The pretrainings are quality.yaml's: the same cells in one sweep folder.
    quality = {c.id for c in plan_of("quality", tmp_path).of_stage("pretrain")}
    assert {c.id for c in main.of_stage("pretrain")} <= quality

    bonus = plan_of("rl-science-learned-env", tmp_path)
    trained = next(
        c for c in main.of_stage("pretrain")
        if c.axes == {"algorithm": "tcc", "embodiment": "longstick", "preset": "cpu-small",
                      "variant": "trained"}
    )  # fmt: skip
    assert [c.id for c in bonus.of_stage("pretrain")] == [trained.id]
    for cell in bonus.of_stage("train-rl"):
        c = cell.config
        assert (c["reward"], c["env_reward_weight"], c["steps"]) == ("learned+env", 1.0, 75_000)
        assert c["reward_run"] == str(tmp_path / trained.path)

    same = plan_of("rl-science-same", tmp_path)
    (encoder,) = same.of_stage("pretrain")
    assert encoder.config["data"]["embodiments"] == ["mediumstick"]
    assert encoder.config["data"]["holdout"] is None
    assert {c.config["steps"] for c in same.of_stage("train-rl")} == {250_000}
    assert [c.config["seed"] for c in same.of_stage("train-rl")] == [0, 1, 2]


@pytest.mark.slow  # a whole sweep, if a tiny one
def test_first_light_grid_runs_end_to_end_and_reports(tmp_path):
    """first-light.yaml's axes (the untrained variant, debris_height) with the tiny
    grid's stages: every cell runs, a rerun runs none, and the report has every reward."""
    grid = yaml.safe_load((GRIDS / "first-light.yaml").read_text())
    grid["stages"] = yaml.safe_load(TINY.read_text())["stages"]
    grid["stages"]["collect"]["set"].remove("embodiments=longstick,gripper")
    grid["stages"]["collect"]["set"].append("embodiments=mediumstick,gripper")
    grid["axes"]["seeds"] = [0]
    path = tmp_path / "first-light.yaml"
    path.write_text(yaml.safe_dump(grid))
    out = tmp_path / "sweep"
    result = CliRunner().invoke(app, ["sweep", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    plan = read_plan(out)
    assert set(plan.status().values()) == {"done"} and len(plan.of_stage("train-rl")) == 4
    again = CliRunner().invoke(app, ["sweep", str(path), "-o", str(out)])
    assert again.exit_code == 0 and "0 to run" in again.output
    report = CliRunner().invoke(app, ["report", str(out), "-o", str(tmp_path / "report")])
    assert report.exit_code == 0, report.output
    table = (tmp_path / "report" / "results.md").read_text()
    for label in ("tcc [trained]", "tcc [untrained]", "env [trained]", "debris_height [trained]"):
        assert f"| mediumstick | {label} | 1 |" in table
