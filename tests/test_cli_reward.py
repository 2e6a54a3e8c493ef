"""``xirl embed-goal`` and ``xirl eval-alignment`` on a tiny run: files, figures, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.evaluation.encoder_report import evaluate_encoder
from xirl_core.pretrain import pretrain
from xirl_core.reward.model import MIN_SEPARATION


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
        top = entry["best_finished"]["reward"]
        assert entry["optimum_margin"] == pytest.approx(top - best)
        shown = (f"{entry['finish_margin']:+.3f}", f"{entry['optimum_margin']:+.3f}", body)
        rows = result.stdout.splitlines()
        assert any(all(s in line for s in shown) for line in rows), result.stdout


def test_eval_alignment_scenes_need_a_goal_and_xmagical(trained, tiny_dataset, tmp_path):
    assert invoke("embed-goal", str(trained)).exit_code == 0
    result = invoke("eval-alignment", str(trained), "--rollouts", "0", "--scenes")
    assert result.exit_code == 1 and "not an X-MAGICAL dataset" in result.stderr
    bare = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path / "bare")
    result = invoke("eval-alignment", str(bare), "--rollouts", "0", "--scenes")
    assert result.exit_code == 1 and f"run `xirl embed-goal {bare}` first" in result.stderr


def test_eval_alignment_scores_a_kept_checkpoint_without_writing(trained, tmp_path):
    """``--checkpoint ITER``: that checkpoint's figures, its reward made in memory; the
    model's checkpoint gives the figures of the run's own reward."""
    assert invoke("embed-goal", str(trained)).exit_code == 0
    before = {p.name: p.read_bytes() for p in trained.iterdir() if p.is_file()}
    reports = {}
    for name, extra in (("3", ["--checkpoint", "3"]), ("6", ["--checkpoint", "6"]), ("model", [])):
        out = tmp_path / f"{name}.json"
        result = invoke(
            "eval-alignment", str(trained), "--rollouts", "0", "--json", str(out), *extra
        )
        assert result.exit_code == 0, result.output
        reports[name] = json.loads(out.read_text())
    assert reports["3"]["checkpoint"] == "iter_0000003.pt" and reports["3"]["has_reward"]
    assert "checkpoint" not in reports["model"]
    assert reports["6"]["embodiments"] == reports["model"]["embodiments"]
    assert reports["3"]["embodiments"] != reports["6"]["embodiments"]
    assert {p.name: p.read_bytes() for p in trained.iterdir() if p.is_file()} == before
    result = invoke("eval-alignment", str(trained), "--rollouts", "0", "--checkpoint", "4")
    assert result.exit_code == 1
    assert "has no checkpoint of iteration 4 (kept: 3, 6)" in one_error(result)


@pytest.fixture
def collapsed(tiny_dataset, tmp_path):
    """A run whose encoder maps every frame to about one point: its head's weights are
    1e-6 of what they were, so every embedding is the head's bias give or take 1e-7
    (how a collapsed run ends: its weights decayed to ~0 before its bias did)."""
    from xirl_core import encoder_runs

    run = pretrain(tiny_config(tiny_dataset, max_iters=1), tmp_path / "collapsed")
    path = encoder_runs.model_checkpoint(run)
    state = torch.load(path, weights_only=True)
    state["model"]["head.weight"].mul_(1e-6)
    torch.save(state, path)
    return run


def one_error(result) -> str:
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.exit_code == 1 and len(errors) == 1, result.output
    return errors[0]


def test_embed_goal_refuses_an_encoder_that_learned_nothing_unless_forced(collapsed):
    error = one_error(invoke("embed-goal", str(collapsed)))
    assert "does not separate first from last frames" in error
    assert f"xirl embed-goal --force {collapsed}" in error
    assert not (collapsed / "reward.json").exists() and not (collapsed / "goal.npy").exists()
    result = invoke("embed-goal", "--force", str(collapsed))
    assert result.exit_code == 0, result.output
    info = json.loads((collapsed / "reward.json").read_text())
    assert info["forced"] and info["first_frame_separation"] < MIN_SEPARATION
    # forced once, the reward is the user's choice: eval-alignment takes it
    assert invoke("eval-alignment", str(collapsed), "--rollouts", "0").exit_code == 0


def test_eval_alignment_of_a_collapsed_checkpoint_is_one_error_line(collapsed):
    """``--checkpoint`` makes no reward of an encoder that learned nothing (and no forced
    one behind the user's back), and writes nothing to the run."""
    from xirl_core import encoder_runs

    iteration = int(encoder_runs.model_checkpoint(collapsed).stem.split("_")[1])
    args = ["eval-alignment", str(collapsed), "--rollouts", "0", "--checkpoint", str(iteration)]
    error = one_error(invoke(*args))
    assert f"iter_{iteration:07d}.pt of {collapsed} does not separate first from last" in error
    assert not (collapsed / "reward.json").exists() and not (collapsed / "goal.npy").exists()


def test_a_trained_encoders_reward_records_its_separation(trained):
    assert invoke("embed-goal", str(trained)).exit_code == 0
    info = json.loads((trained / "reward.json").read_text())
    goal = np.load(trained / "goal.npy")
    separation = info["mean_first_frame_distance"] / np.linalg.norm(goal)
    assert info["first_frame_separation"] == pytest.approx(separation)
    assert separation > MIN_SEPARATION and "forced" not in info


@pytest.mark.parametrize("recorded", [True, False])
def test_a_reward_of_an_encoder_that_learned_nothing_is_refused_before_any_work(
    collapsed, recorded, monkeypatch
):
    """As embed-goal wrote it before it checked (``recorded`` False: no separation in
    reward.json, so it comes from goal.npy), without --force: eval-alignment and
    train-rl refuse it with embed-goal's line, before embedding or training anything."""
    assert invoke("embed-goal", "--force", str(collapsed)).exit_code == 0
    path = collapsed / "reward.json"
    info = json.loads(path.read_text())
    del info["forced"]
    if not recorded:
        del info["first_frame_separation"]
    path.write_text(json.dumps(info))
    import xirl_core.evaluation.encoder_report as report

    monkeypatch.setattr(report, "_embed", lambda *a: pytest.fail("embedded frames"))
    refused = one_error(invoke("eval-alignment", str(collapsed), "--rollouts", "0"))
    assert "does not separate first from last frames" in refused
    assert f"xirl embed-goal --force {collapsed}" in refused
    rl_args = ["--embodiment", "gripper", "--reward", "tcc", "--pretrained", str(collapsed)]
    rl = one_error(invoke("train-rl", *rl_args, "--out", str(collapsed.parent / "rl")))
    assert rl == refused
    assert not (collapsed.parent / "rl").exists()
