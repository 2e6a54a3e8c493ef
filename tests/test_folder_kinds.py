"""The wrong kind of folder: every command that takes one says what it was given and what
it needs ("X is an RL run; this needs a pretraining run (made by `xirl pretrain`)"),
in one line, before it writes anything. Before, these were a KeyError, a dump of
validation errors, or a misleading "embed its goal first"; and ``collect --out`` wrote
a dataset into a run folder or among the user's files."""

from __future__ import annotations

import pytest
from conftest import TINY_GRID, tiny_rl_config
from test_pretrain import tiny_config  # noqa: E402 (tests share the tiny config)
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.folder_kinds import DATASET, PRETRAINING_RUN, RL_RUN, SWEEP, folder_kind
from xirl_core.pretrain import write_untrained_run
from xirl_core.rl import train_sac
from xirl_core.sweep import build_plan, load_grid
from xirl_core.sweep.plan import write_plan

RL_NEEDS_PRETRAINING = "{rl} is an RL run; this needs a pretraining run (made by `xirl pretrain`)"
PRETRAINING_NEEDS_RL = "{pre} is a pretraining run; this needs an RL run (made by `xirl train-rl`)"


@pytest.fixture(scope="module")
def folders(tiny_dataset, tmp_path_factory):
    """One folder of each kind, and one of the user's files."""
    root = tmp_path_factory.mktemp("kinds")
    pre = write_untrained_run(tiny_config(tiny_dataset), root / "pre")
    rl = tiny_rl_config(
        steps=8,
        seed_steps=8,
        max_episode_steps=4,
        eval_every=8,
        eval_episodes=1,
        eval_videos=0,
        sac={"hidden_sizes": [8], "batch_size": 4},
    )
    train_sac(rl, root / "rl")
    write_plan(build_plan(load_grid(TINY_GRID), root / "sweep"))
    (root / "mine").mkdir()
    (root / "mine" / "notes.txt").write_text("mine")
    names = {"data": tiny_dataset, "pre": pre, "rl": root / "rl", "sweep": root / "sweep"}
    return {**names, "mine": root / "mine", "root": root}


def test_each_kind_is_recognised(folders):
    kinds = {name: folder_kind(folders[name]) for name in ("data", "pre", "rl", "sweep", "mine")}
    assert kinds == {
        "data": DATASET,
        "pre": PRETRAINING_RUN,
        "rl": RL_RUN,
        "sweep": SWEEP,
        "mine": None,
    }
    assert folder_kind(folders["root"] / "missing") is None
    assert folder_kind(folders["mine"] / "notes.txt") is None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["eval-alignment", "{rl}"], RL_NEEDS_PRETRAINING),
        (["eval-alignment", "{data}"], "{data} is a dataset; this needs a pretraining run"),
        (["embed-goal", "{rl}"], RL_NEEDS_PRETRAINING),
        (["visualize", "reward", "--run", "{rl}", "{data}/valid/gripper/4"], RL_NEEDS_PRETRAINING),
        (["pretrain", "--resume", "--out", "{rl}"], RL_NEEDS_PRETRAINING),
        (["pretrain", "--resume", "--out", "{sweep}"], "{sweep} is a sweep; this needs a pretrai"),
        (["train-rl", "--resume", "--out", "{pre}"], PRETRAINING_NEEDS_RL),
        (
            ["train-rl", "--embodiment", "longstick", "--reward", "tcc", "--pretrained", "{rl}"],
            RL_NEEDS_PRETRAINING,
        ),
        (
            ["collect", "--policy", "checkpoint:{pre}", "--embodiments", "longstick"],
            PRETRAINING_NEEDS_RL,
        ),
        (["collect", "--out", "{rl}"], "{rl} is an RL run, not a dataset; collect into another"),
        (["collect", "--out", "{pre}", "--overwrite"], "{pre} is a pretraining run, not a data"),
        (["collect", "--out", "{mine}"], "{mine} is not empty and is not a dataset"),
    ],
)
def test_a_folder_of_the_wrong_kind_is_named_in_one_line(folders, tmp_path, args, message):
    def fill(text: str) -> str:
        return text.format(**{k: str(v) for k, v in folders.items()})

    before = sorted(p.relative_to(folders["root"]) for p in folders["root"].rglob("*"))
    extra = ["-o", str(tmp_path / "out.png")] if args[:2] == ["visualize", "reward"] else []
    if args[0] == "collect":
        extra = ["--num-demos", "1", "--image-size", "32"]
        extra += [] if "--policy" in args else ["--policy", "random"]
        extra += [] if "--out" in args else ["--out", str(tmp_path / "ds")]
    result = CliRunner().invoke(app, [fill(a) for a in args] + extra)
    assert result.exit_code == 1, result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and fill(message) in errors[0], result.stderr
    assert "Traceback" not in result.output
    after = sorted(p.relative_to(folders["root"]) for p in folders["root"].rglob("*"))
    assert after == before  # nothing written into any of them


def test_collect_writes_beside_the_users_files_when_told_to(folders, tmp_path):
    import shutil

    mine = tmp_path / "mine"
    shutil.copytree(folders["mine"], mine)
    args = ["--out", str(mine), "--overwrite", "--num-demos", "1", "--image-size", "32"]
    tiny = ["--embodiments", "longstick", "--policy", "random", "--max-steps", "4"]
    result = CliRunner().invoke(app, ["collect", *args, *tiny])
    assert result.exit_code == 0, result.output
    assert (mine / "notes.txt").read_text() == "mine" and folder_kind(mine) == DATASET
