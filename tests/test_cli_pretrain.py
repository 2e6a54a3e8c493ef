"""``xirl pretrain`` from the command line: layered settings, default run folders,
resuming, and one-line errors that leave nothing behind."""

from __future__ import annotations

import json

import pytest
import torch
import yaml
from conftest import moving_square, tiny_pretrain_args
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import encoder_runs
from xirl_core import run_folder as rf
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data import codec

TINY = [*tiny_pretrain_args(16), "--max-iters", "2"]


def run(*args: str):
    return CliRunner().invoke(app, ["pretrain", *args])


@pytest.fixture(autouse=True)
def _restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_holdout_run_with_default_folder_and_summary(tiny_dataset, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("--data", str(tiny_dataset), "--holdout", "gripper", *TINY)
    assert result.exit_code == 0, result.output
    folder = tmp_path / "runs" / "pretrain" / "tcc-holdout-gripper"
    config = PretrainConfig.load_yaml(folder / "config.yaml")
    assert config.preset == "cpu" and config.data.holdout == "gripper"  # no GPU here
    assert config.data.image_size == 16 and config.train.max_iters == 2
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["embodiments"] == ["longstick"] and meta["preset"] == "cpu"
    assert "run folder: runs/pretrain/tcc-holdout-gripper" in result.stdout
    row = next(line for line in result.stdout.splitlines() if "(held out)" in line)
    assert row.split()[0] == "gripper" and len(row.split()) == 6  # loss, tau, tau cross
    assert config.model.encoder == "resnet18"  # the cpu preset's encoder, random init
    assert "encoder resnet18: random weights" in result.stderr


def test_same_embodiment_folder_name_and_config_file(tiny_dataset, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump({"loss": {"temperature": 0.5}}))
    result = run(
        "--data", str(tiny_dataset), "--embodiments", "longstick", "--config", "mine.yaml", *TINY
    )
    assert result.exit_code == 0, result.output
    folder = tmp_path / "runs" / "pretrain" / "tcc-same-longstick"
    config = PretrainConfig.load_yaml(folder / "config.yaml")
    assert config.loss.temperature == 0.5 and config.data.embodiments == ["longstick"]


def test_paper_preset_resnet_without_imagenet_weights_says_so(tiny_dataset, tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "hub"))
    out = tmp_path / "run"
    result = run("--data", str(tiny_dataset), "--preset", "paper", "--out", str(out), *TINY)
    assert result.exit_code == 0, result.output
    config = PretrainConfig.load_yaml(out / "config.yaml")
    assert config.preset == "paper" and config.model.encoder == "resnet18"
    assert config.loss.temperature == 1.0 and config.optim.lr == 1e-5
    said = " ".join(result.stderr.split())  # rich wraps the line at the console's width
    assert (
        "encoder resnet18: random weights (no ImageNet checkpoint: put torchvision's "
        "resnet18-*.pth in"
    ) in said
    assert "or pass --set model.weights=PATH)" in said and ") weights" not in said
    assert json.loads((out / "metadata.json").read_text())["init_weights"].startswith("random")


def test_resume_continues_and_an_existing_run_needs_it(tiny_dataset, tmp_path):
    out = str(tmp_path / "run")
    assert run("--data", str(tiny_dataset), "--out", out, *TINY).exit_code == 0
    again = run("--data", str(tiny_dataset), "--out", out, *TINY)
    assert again.exit_code == 1 and "already holds a run; add --resume" in again.stderr
    more = run("--resume", "--out", out, "--max-iters", "4")
    assert more.exit_code == 0, more.output
    assert encoder_runs.load_checkpoint(tmp_path / "run")["iteration"] == 4
    changed = run("--resume", "--out", out, "--max-iters", "5", "--set", "loss.temperature=0.3")
    assert changed.exit_code == 1 and "loss.temperature: 0.1 -> 0.3" in changed.stderr


def test_a_run_resumes_from_any_directory(tiny_dataset, tmp_path, monkeypatch):
    (tmp_path / "project").mkdir()
    (tmp_path / "project" / "data").symlink_to(tiny_dataset)
    monkeypatch.chdir(tmp_path / "project")
    assert run("--data", "data", "--out", "run", *TINY).exit_code == 0
    stored = PretrainConfig.load_yaml(tmp_path / "project" / "run" / "config.yaml")
    assert stored.data.root == tmp_path / "project" / "data"  # absolute, not as typed
    monkeypatch.chdir(tmp_path)
    more = run("--resume", "--out", "project/run", "--max-iters", "3")
    assert more.exit_code == 0, more.output
    assert encoder_runs.load_checkpoint(tmp_path / "project" / "run")["iteration"] == 3


def test_an_older_run_with_relative_paths_still_resumes(tiny_dataset, tmp_path, monkeypatch):
    """Run folders written before paths were stored absolute hold them as typed,
    relative to where the run was started: resumed from there they are the same run."""
    (tmp_path / "data").symlink_to(tiny_dataset)
    monkeypatch.chdir(tmp_path)
    assert run("--data", "data", "--out", "run", *TINY).exit_code == 0
    path = tmp_path / "run" / "config.yaml"
    for iters, command in ((3, ["--resume"]), (4, ["--resume", "--data", "data", *TINY])):
        old = yaml.safe_load(path.read_text())
        old["data"]["root"] = "data"
        path.write_text(yaml.safe_dump(old, sort_keys=False))
        more = run(*command, "--out", "run", "--max-iters", str(iters))
        assert more.exit_code == 0, more.output
        assert PretrainConfig.load_yaml(path).data.root == tmp_path / "data"
        assert encoder_runs.load_checkpoint(tmp_path / "run")["iteration"] == iters


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "loss.temperature=-1"], "invalid loss.temperature -1: Input should be greater"),
        (["--set", "loss.temp=1"], "unknown setting 'loss.temp'; keys at loss: loss_type"),
        (["--set", "temperature"], "--set expects key=value"),
        (["--holdout", ".arm"], "invalid data.holdout '.arm': '.arm' cannot be a category"),
        (["--holdout", "shortstick", *TINY], "holdout 'shortstick' is in neither"),
        (["--embodiments", "shortstick", *TINY], "embodiment 'shortstick' not found"),
        ([*TINY, "--set", "data.videos_per_batch=9"], "a batch holds data.videos_per_batch=9"),
        (["--preset", "gpu"], "unknown preset 'gpu'; known: paper, cpu, cpu-small"),
        (["--data", "/no/such/dataset"], "dataset folder not found: /no/such/dataset"),
        (["--config", "/no/such.yaml"], "config file not found: /no/such.yaml"),
        (["--resume"], "--resume needs --out"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tiny_dataset, tmp_path, args, message):
    out = tmp_path / "run"
    base = ["--out", str(out)] if "--resume" not in args else []
    if "--data" not in args:
        base += ["--data", str(tiny_dataset)]
    result = run(*base, *args)
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0]
    assert not out.exists()
    assert "run:" not in result.stderr  # the run line comes once the inputs are checked


def test_resume_of_an_empty_folder_is_refused(tmp_path):
    result = run("--resume", "--out", str(tmp_path))
    assert result.exit_code == 1 and "nothing to resume" in result.stderr


def test_trains_on_video_files(tmp_path):
    """A folder of .mp4/.avi files per embodiment (any task, no dataset.json) trains too."""
    root = tmp_path / "videos"
    for emb, colour in (("longstick", (220, 40, 40)), ("gripper", (40, 200, 60))):
        for i, n in enumerate((12, 14, 10)):
            split = "train" if i < 2 else "valid"
            (root / split / emb).mkdir(parents=True, exist_ok=True)
            suffix = ".mp4" if i % 2 == 0 else ".avi"
            codec.write_video(root / split / emb / f"{i}{suffix}", moving_square(n, 32, colour))
    out = tmp_path / "run"
    result = run("--data", str(root), "--out", str(out), *TINY)
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["train_videos"] == {"gripper": 2, "longstick": 2}
    assert any("valid/tau_cross/gripper" in r for r in rf.read_metrics(out))


@pytest.mark.parametrize("algo", ["tcn", "lifs", "goal-classifier", "simclr"])
def test_every_baseline_trains_through_the_command_and_gives_a_reward(
    algo, tiny_dataset, tmp_path, monkeypatch
):
    """--algo NAME with its cpu preset: the default folder, the algorithm's own
    settings in config.yaml, then embed-goal and eval-alignment on the run, and the
    reward train-rl takes (--reward NAME finds the run in its default folder)."""
    from xirl_core.rl.reward_choice import reward_layer

    monkeypatch.chdir(tmp_path)
    result = run("--data", str(tiny_dataset), "--holdout", "gripper", "--algo", algo, *TINY)
    assert result.exit_code == 0, result.output
    folder = tmp_path / "runs" / "pretrain" / f"{algo}-holdout-gripper"
    config = PretrainConfig.load_yaml(folder / "config.yaml")
    assert config.algo == algo and config.preset == "cpu" and config.train.max_iters == 2
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["algo"] == algo and meta["iterations"] == 2
    cli = CliRunner()
    goal = cli.invoke(app, ["embed-goal", str(folder)])
    assert goal.exit_code == 0, goal.output
    out = tmp_path / "align.json"
    align = cli.invoke(app, ["eval-alignment", str(folder), "--json", str(out), "--rollouts", "0"])
    assert align.exit_code == 0, align.output
    held = json.loads(out.read_text())["embodiments"]["gripper"]
    assert held["held_out"] and -1.0 <= held["cross"]["kendall_tau"] <= 1.0
    assert -1.0 <= held["reward"]["demos_spearman"] <= 1.0
    layer = reward_layer(algo, "gripper")
    assert layer["reward_run"] == f"runs/pretrain/{algo}-holdout-gripper"


@pytest.mark.parametrize(
    ("algo", "args", "message"),
    [
        ("tcn", ["--set", "loss.loss_type=1"], "unknown setting 'loss.loss_type'; keys at loss"),
        ("tcn", ["--set", "loss.margin=0"], "invalid loss.margin 0: Input should be greater"),
        ("goal-classifier", ["--set", "model.embedding_dim=8"], "needs model.embedding_dim 1"),
        ("lifs", ["--set", "train.eval_batches=0"], "invalid train.eval_batches 0: early stopping"),
        ("byol", [], "unknown algorithm 'byol'; known: tcc, xirl, tcn"),
    ],
)  # fmt: skip
def test_bad_algorithm_settings_are_one_line_naming_the_key(
    algo, args, message, tiny_dataset, tmp_path
):
    out = tmp_path / "run"
    result = run("--data", str(tiny_dataset), "--out", str(out), "--algo", algo, *args)
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0]
    assert not out.exists()


def test_the_progress_bar_names_the_cross_body_figure():
    import io

    from rich.console import Console

    from xirl_cli.commands.pretrain import PretrainProgress

    config = PretrainConfig.model_validate({"data": {"holdout": "gripper"}})
    progress = PretrainProgress(config, Console(file=io.StringIO()))
    record = {"iter": 3, "valid/loss": 0.25, "valid/tau_cross/gripper": 0.8123}
    assert progress.describe_valid(record) == "valid 0.2500 cross-body tau gripper 0.812"
