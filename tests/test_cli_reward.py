"""``xirl embed-goal`` and ``xirl eval-alignment`` on a tiny run: files, figures, errors."""

from __future__ import annotations

import json

import pytest
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.evaluation.encoder_report import evaluate_encoder
from xirl_core.train import pretrain


@pytest.fixture(scope="module")
def trained(tiny_dataset, tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli") / "run"
    config = tiny_config(tiny_dataset).to_dict()
    config["data"]["holdout"] = "gripper"
    return pretrain(PretrainConfig.model_validate(config), folder)


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def test_embed_goal_writes_the_reward_files(trained):
    result = invoke("embed-goal", str(trained))
    assert result.exit_code == 0, result.output
    info = json.loads((trained / "reward.json").read_text())
    assert info["embodiments"] == ["longstick"] and info["num_videos"] == 4
    assert f"distance_scale {info['distance_scale']:.4g}" in result.stdout
    assert (trained / "goal.npy").is_file()


def test_eval_alignment_table_and_json(trained, tmp_path):
    assert invoke("embed-goal", str(trained)).exit_code == 0
    out = tmp_path / "figures.json"
    result = invoke("eval-alignment", str(trained), "--json", str(out), "--rollouts", "0")
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    gripper, longstick = report["embodiments"]["gripper"], report["embodiments"]["longstick"]
    assert gripper["held_out"] and not longstick["held_out"] and longstick["trained_on"]
    assert gripper["videos"] == 2 and report["has_reward"]
    for entry in (gripper, longstick):
        assert -1.0 <= entry["within"]["kendall_tau"] <= 1.0
        assert 0.0 <= entry["cross"]["cycle_2way"] <= 1.0
        assert entry["within"]["cycle_3way"] is None  # 2 videos make no 3-way cycle
        assert -1.0 <= entry["reward"]["demos_spearman"] <= 1.0
        assert entry["reward"]["rollouts_spearman"] is None  # not an X-MAGICAL dataset
    row = next(line for line in result.stdout.splitlines() if "gripper (held out)" in line)
    assert f"{gripper['within']['kendall_tau']:.3f}" in row
    assert report == evaluate_encoder(trained, split="valid", rollouts=0)


def test_eval_alignment_without_goal_says_which_command(tiny_dataset, tmp_path):
    run = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path / "run")
    result = invoke("eval-alignment", str(run), "--embodiments", "longstick", "--rollouts", "0")
    assert result.exit_code == 0, result.output
    assert f"run `xirl embed-goal {run}` first" in result.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["embed-goal", "/no/run"], "not a pretraining run"),
        (["embed-goal", "RUN", "--distance", "cosine"], "unknown distance 'cosine'"),
        (["eval-alignment", "RUN", "--split", "test"], "--split must be train or valid"),
        (["eval-alignment", "RUN", "--rollouts", "-1"], "--rollouts must be at least 0"),
        (["eval-alignment", "RUN", "--embodiments", "mediumstick"], "'mediumstick' not found"),
        (["eval-alignment", "RUN", "--data", "/no/data"], "dataset folder not found"),
    ],
)
def test_errors_are_one_line(trained, args, message):
    result = invoke(*[str(trained) if a == "RUN" else a for a in args])
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0]


def test_eval_alignment_scenes_on_an_xmagical_dataset(xmagical_goal_run, tmp_path):
    """``--scenes``: a finish margin per body in the table and the JSON."""
    run = xmagical_goal_run
    out = tmp_path / "scenes.json"
    args = ["eval-alignment", str(run), "--rollouts", "0", "--scenes", "--json", str(out)]
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    scenes = json.loads(out.read_text())["scenes"]
    assert list(scenes) == ["gripper", "longstick"]
    for body, entry in scenes.items():
        worst, best = entry["worst_finished"]["reward"], entry["best_unfinished"]["reward"]
        assert entry["finish_margin"] == pytest.approx(worst - best)
        rows = [
            line for line in result.stdout.splitlines() if entry["worst_finished"]["name"] in line
        ]
        assert any(f"{entry['finish_margin']:+.3f}" in line and body in line for line in rows)


def test_eval_alignment_scenes_need_a_goal_and_xmagical(trained, tiny_dataset, tmp_path):
    assert invoke("embed-goal", str(trained)).exit_code == 0
    result = invoke("eval-alignment", str(trained), "--rollouts", "0", "--scenes")
    assert result.exit_code == 1 and "not an X-MAGICAL dataset" in result.stderr
    bare = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path / "bare")
    result = invoke("eval-alignment", str(bare), "--rollouts", "0", "--scenes")
    assert result.exit_code == 1 and f"run `xirl embed-goal {bare}` first" in result.stderr
