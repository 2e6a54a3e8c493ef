"""``xirl train-rl`` from the command line: presets, the learned reward's run checks,
default folders, resuming, and one-line errors that write nothing."""

from __future__ import annotations

import json

import pytest
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.config.rl import RLConfig
from xirl_core.pretrain import write_untrained_run
from xirl_core.reward import embed_goal
from xirl_core.run_folder import read_metrics

TINY = [
    "--steps", "48",
    "--eval-every", "48",
    "--eval-episodes", "1",
    "--set", "seed_steps=16",
    "--set", "num_envs=4",
    "--set", "max_episode_steps=12",
    "--set", "log_every=16",
    "--set", "eval_videos=1",
    "--set", "video_size=32",
    "--set", "sac.hidden_sizes=[16, 16]",
    "--set", "sac.batch_size=8",
    "--set", "device=cpu",
]  # fmt: skip


def invoke(*args: str):
    return CliRunner().invoke(app, ["train-rl", *args])


@pytest.fixture(scope="module")
def tcc_run(tiny_dataset, tmp_path_factory):
    """A pretraining run with its goal, where `xirl pretrain --holdout longstick` puts it."""
    root = tmp_path_factory.mktemp("cwd")
    run = write_untrained_run(
        tiny_config(tiny_dataset), root / "runs/pretrain/tcc-holdout-longstick"
    )
    embed_goal(run)
    return root


def test_env_reward_run_with_default_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = invoke("--embodiment", "longstick", "--reward", "env", "--seed", "3", *TINY)
    assert result.exit_code == 0, result.output
    run = tmp_path / "runs/rl/env-longstick-s3"
    config = RLConfig.load_yaml(run / "config.yaml")
    assert config.preset == "cpu" and config.reward == "env" and config.seed == 3
    assert config.updates_per_step == 1.0  # the cpu preset: the reference's update rate
    records = read_metrics(run)
    assert all("step" in r for r in records)
    evals = [r for r in records if "eval/success" in r]
    assert [r["step"] for r in evals] == [48] and 0.0 <= evals[0]["eval/success"] <= 1.0
    assert (run / "videos" / "step_0000048_ep0.mp4").is_file()
    assert "final eval success" in result.stdout


def test_named_preset_is_a_layer_the_flags_go_over(tmp_path):
    out = tmp_path / "small"
    result = invoke(
        "--embodiment", "longstick", "--reward", "env", "--preset", "cpu-small",
        "--out", str(out), *TINY,
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    config = RLConfig.load_yaml(out / "config.yaml")
    assert (config.preset, config.updates_per_step) == ("cpu-small", 0.5)
    assert (config.steps, config.eval_episodes) == (48, 1)  # the flags over the preset


def test_learned_reward_defaults_to_the_pretraining_runs_folder(tcc_run, monkeypatch):
    monkeypatch.chdir(tcc_run)
    result = invoke("--embodiment", "longstick", "--reward", "xirl", "--env-reward-weight", "2",
                    *TINY)  # fmt: skip
    assert result.exit_code == 0, result.output
    config = RLConfig.load_yaml(tcc_run / "runs/rl/xirl-longstick-s0/config.yaml")
    assert config.reward == "learned+env" and config.env_reward_weight == 2.0
    # stored absolute: a resume from another directory finds the same reward
    assert config.reward_run == tcc_run / "runs/pretrain/tcc-holdout-longstick"
    monkeypatch.chdir(tcc_run / "runs")
    more = invoke("--resume", "--out", "rl/xirl-longstick-s0", "--steps", "96")
    assert more.exit_code == 0, more.output
    assert read_metrics(tcc_run / "runs/rl/xirl-longstick-s0")[-1]["step"] == 96


def test_paper_preset_takes_the_papers_steps():
    from xirl_cli.commands.train_rl import resolve_config

    config = resolve_config("mediumstick", "env", None, None, None, None, "paper", None, [],
                            None, None, None, None, False)  # fmt: skip
    assert config.preset == "paper" and config.steps == 250_000 and config.eval_episodes == 50
    assert config.sac.hidden_sizes == [1024, 1024] and config.sac.batch_size == 1024


def test_resume_continues_to_more_steps(tmp_path):
    out = tmp_path / "run"
    assert invoke("--embodiment", "longstick", "--out", str(out), *TINY).exit_code == 0
    again = invoke("--embodiment", "longstick", "--out", str(out), *TINY)
    assert again.exit_code == 1 and "already holds a run; add --resume" in again.stderr
    other = invoke("--resume", "--out", str(out), "--set", "sac.lr=0.001")
    assert other.exit_code == 1 and "holds a run with other settings" in other.stderr
    assert "run:" not in other.stderr  # refused before the run is announced
    more = invoke("--resume", "--out", str(out), "--steps", "96", "--eval-every", "48")
    assert more.exit_code == 0, more.output
    steps = [r["step"] for r in read_metrics(out) if "eval/success" in r]
    assert steps == [48, 96]
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["finished"] is True


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--reward", "tcc"], "no pretraining run at runs/pretrain/tcc-holdout-longstick: make it"),
        (["--reward", "foo"], "unknown reward 'foo'; known: env, debris_height, tcc"),
        (["--reward", "env", "--pretrained", "x"], "--pretrained is for learned rewards"),
        (["--set", "sac.lr=-1"], "invalid sac.lr -1: Input should be greater than 0"),
        (["--preset", "gpu"], "unknown preset 'gpu'; known: cpu, cpu-small, paper"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    result = invoke("--embodiment", "longstick", *args)
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], result.stderr
    assert not (tmp_path / "runs" / "rl").exists()


def test_a_run_of_another_algorithm_or_without_goal_is_refused(tiny_dataset, tmp_path):
    bare = write_untrained_run(tiny_config(tiny_dataset), tmp_path / "bare")
    result = invoke("--embodiment", "longstick", "--reward", "tcc", "--pretrained", str(bare))
    assert result.exit_code == 1 and f"run `xirl embed-goal {bare}` first" in result.stderr


def test_a_folder_that_is_not_a_run_is_named_so_and_not_suggested_as_out(tiny_dataset, tmp_path,
                                                                         monkeypatch):  # fmt: skip
    """--pretrained pointing at a dataset: never suggest writing a run into it."""
    monkeypatch.chdir(tmp_path)
    result = invoke("--embodiment", "longstick", "--reward", "tcc", "--pretrained",
                    str(tiny_dataset))  # fmt: skip
    assert result.exit_code == 1, result.output
    (error,) = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert f"{tiny_dataset} is not a pretraining run (no config.yaml)" in error
    assert "--out runs/pretrain/tcc-holdout-longstick" in error
    assert f"--data {tiny_dataset}" in error  # it is a dataset: train on it
    assert f"--out {tiny_dataset}" not in error
    assert not (tmp_path / "runs").exists()
