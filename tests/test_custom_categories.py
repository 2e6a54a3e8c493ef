"""A user's own category names (not X-MAGICAL's bodies) in ``--holdout`` and
``--embodiments``: pretraining holds one out, embed-goal and eval-alignment follow, an
unknown name is one error line that writes nothing, and X-MAGICAL's names keep their
canonical spelling."""

from __future__ import annotations

import json

import pytest
import torch
from conftest import moving_square, tiny_pretrain_args
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core import run_folder as rf
from xirl_core.config.collect import CollectConfig
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data import codec

COLOURS = {"disc": (60, 140, 60), "box": (160, 90, 30)}
TINY = [*tiny_pretrain_args(32), "--max-iters", "4"]


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def one_error(result) -> str:
    """The one ``error:`` line of a refused command (and it exited non-zero)."""
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, result.stderr
    return errors[0]


def table_rows(stdout: str) -> list[str]:
    """The first cells of eval-alignment's table rows (its header is drawn with '┃')."""
    return [line.split("│")[1].strip() for line in stdout.splitlines() if "│" in line]


@pytest.fixture(autouse=True)
def _restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def own_videos(tmp_path_factory):
    """.mp4 videos of two made-up categories, 3 train + 2 valid each, 32 px."""
    root = tmp_path_factory.mktemp("own") / "videos"
    for category, colour in COLOURS.items():
        for i, n in enumerate((12, 14, 10, 11, 13)):
            split = "train" if i < 3 else "valid"
            (root / split / category).mkdir(parents=True, exist_ok=True)
            codec.write_video(root / split / category / f"{i}.mp4", moving_square(n, 32, colour))
    return root


@pytest.fixture(scope="module")
def held_out_disc(own_videos, tmp_path_factory):
    """``xirl pretrain --holdout disc`` on the own videos: the run folder and its output."""
    out = tmp_path_factory.mktemp("runs") / "run"
    before = torch.get_num_threads()
    result = invoke(
        "pretrain", "--data", str(own_videos), "--holdout", "disc", "--out", str(out), *TINY
    )
    torch.set_num_threads(before)
    assert result.exit_code == 0, result.output
    return out, result


def test_holdout_of_an_own_category_trains_on_the_others(held_out_disc):
    out, result = held_out_disc
    assert PretrainConfig.load_yaml(out / "config.yaml").data.holdout == "disc"
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["holdout"] == "disc" and meta["embodiments"] == ["box"]
    assert meta["train_videos"] == {"box": 3}  # no disc video was trained on
    last = [r for r in rf.read_metrics(out) if "valid/tau_cross/disc" in r][-1]
    assert last["iter"] == 4 and -1.0 <= last["valid/tau_cross/disc"] <= 1.0
    rows = {line.split()[0]: line for line in result.stdout.splitlines() if line.startswith("  ")}
    assert rows["disc"].endswith("(held out)") and "(held out)" not in rows["box"]


def test_goal_and_alignment_of_a_custom_holdout(held_out_disc, tmp_path):
    out, _ = held_out_disc
    goal = invoke("embed-goal", str(out))
    assert goal.exit_code == 0, goal.output
    info = json.loads((out / "reward.json").read_text())
    assert info["embodiments"] == ["box"] and info["num_videos"] == 3
    figures = tmp_path / "figures.json"
    align = invoke("eval-alignment", str(out), "--rollouts", "0", "--json", str(figures))
    assert align.exit_code == 0, align.output
    report = json.loads(figures.read_text())
    disc, box = report["embodiments"]["disc"], report["embodiments"]["box"]
    assert report["holdout"] == "disc" and disc["held_out"] and not disc["trained_on"]
    assert box["trained_on"] and not box["held_out"] and disc["videos"] == 2
    assert table_rows(align.stdout) == ["box", "disc (held out)"]
    only = invoke("eval-alignment", str(out), "--rollouts", "0", "--embodiments", "disc")
    assert only.exit_code == 0, only.output
    assert table_rows(only.stdout) == ["disc (held out)"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--holdout", "ball"], "holdout 'ball' is in neither"),
        (["--embodiments", "box,ball"], "embodiment 'ball' not found in"),
        (["--holdout", ".ball"], "invalid data.holdout '.ball': '.ball' cannot be a category"),
        (["--embodiments", "box,a/b"], "'a/b' cannot be a category folder's name"),
        (["--embodiments", "box", "--holdout", "box"], "cannot be trained on"),
    ],
)
def test_an_unknown_category_is_one_line_and_writes_nothing(own_videos, tmp_path, args, message):
    out = tmp_path / "run"
    result = invoke("pretrain", "--data", str(own_videos), "--out", str(out), *args, *TINY)
    error = one_error(result)
    assert message in error
    if "not found" in message or "in neither" in message:  # the line lists what there is
        assert "box, disc" in error
    assert not out.exists()


@pytest.mark.parametrize(
    ("names", "message"),
    [
        ("ball", "embodiment 'ball' not found in"),
        ("box,.hidden", "invalid --embodiments 'box,.hidden': '.hidden' cannot be a category"),
    ],
)
def test_eval_alignment_of_an_unknown_category_is_one_line(held_out_disc, tmp_path, names, message):
    out, _ = held_out_disc
    figures = tmp_path / "figures.json"
    result = invoke(
        "eval-alignment",
        str(out),
        "--rollouts",
        "0",
        "--embodiments",
        names,
        "--json",
        str(figures),
    )
    error = one_error(result)
    assert message in error and not figures.exists()
    if "not found" in message:
        assert "(has: box, disc)" in error


def test_xmagical_names_keep_their_canonical_spelling():
    config = PretrainConfig.model_validate(
        {"data": {"holdout": "LongStick", "embodiments": "Gripper, shortstick,GRIPPER"}}
    )
    assert config.data.holdout == "longstick"
    assert config.data.embodiments == ["gripper", "shortstick"]
    own = PretrainConfig.model_validate({"data": {"holdout": "Disc", "embodiments": ["box"]}})
    assert own.data.holdout == "Disc" and own.data.embodiments == ["box"]  # kept as written


@pytest.mark.parametrize("bad", ["", " disc", "disc ", "a/b", ".cache", 3])
def test_a_name_that_cannot_be_a_folder_is_refused(bad):
    with pytest.raises(ValueError, match="data.holdout"):
        PretrainConfig.model_validate({"data": {"holdout": bad}})


def test_xmagical_only_settings_stay_strict():
    with pytest.raises(ValueError, match="unknown embodiment 'disc'; known: gripper"):
        CollectConfig.model_validate({"embodiments": ["disc"]})
