"""``xirl_core.run_folder``: the files both kinds of run share, and run folders written
before it (``tests/old_runs/``, from the code before) still read, and resume into the
one metadata schema."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from conftest import tiny_rl_config

from xirl_core.config.pretrain import PretrainConfig
from xirl_core.config.rl import RLConfig
from xirl_core.errors import RunError
from xirl_core.folder_kinds import PRETRAINING_RUN, RL_RUN, folder_kind
from xirl_core.rl import train_sac
from xirl_core.run_folder import (
    METADATA_FILE,
    append_metrics,
    read_config,
    read_metadata,
    read_metrics,
    truncate_metrics,
    write_metadata,
)
from xirl_core.viz.learning_curves import eval_points

OLD_RUNS = Path(__file__).parent / "old_runs"
OLD_RL, OLD_PRETRAIN = OLD_RUNS / "rl", OLD_RUNS / "pretrain"
VERSION_KEYS = {"xirl", "code", "python", "platform", "torch", "numpy", "gymnasium"}


def test_old_run_folders_are_recognised_and_their_configs_load():
    assert folder_kind(OLD_RL) == RL_RUN and folder_kind(OLD_PRETRAIN) == PRETRAINING_RUN
    rl = read_config(OLD_RL, RL_RUN)
    assert isinstance(rl, RLConfig) and (rl.steps, rl.embodiment) == (120, "longstick")
    pre = read_config(OLD_PRETRAIN, PRETRAINING_RUN)
    assert isinstance(pre, PretrainConfig) and pre.model.embedding_dim == 8


def test_an_old_rl_runs_metadata_reads_in_the_one_schema():
    raw = json.loads((OLD_RL / METADATA_FILE).read_text())
    assert "created_at" in raw and "xirl_version" in raw and "versions" not in raw
    meta = read_metadata(OLD_RL, RL_RUN)
    assert meta["started_at"] == raw["created_at"] and "created_at" not in meta
    assert meta["versions"] == {
        "xirl": raw["xirl_version"],
        "python": raw["python"],
        "platform": raw["platform"],
        "torch": raw["torch"],
        "numpy": raw["numpy"],
        "gymnasium": raw["gymnasium"],
    }
    assert not {"xirl_version", "python", "platform", "torch"} & set(meta)
    assert (meta["env_steps"], meta["finished"], meta["obs_dim"]) == (120, True, 48)


def test_an_old_pretraining_runs_metadata_reads_as_written():
    raw = json.loads((OLD_PRETRAIN / METADATA_FILE).read_text())
    assert read_metadata(OLD_PRETRAIN, PRETRAINING_RUN) == raw
    assert raw["versions"]["xirl"] == "0.1.0" and raw["status"] == "finished"


def test_old_metrics_read_by_their_own_keys():
    rl = read_metrics(OLD_RL)
    assert [r["step"] for r in rl] == [60, 120, 120]
    assert eval_points(OLD_RL) == [(120, 0.0)]
    pre = read_metrics(OLD_PRETRAIN)
    assert [r["iter"] for r in pre if "valid/loss" in r] == [0, 3, 6]


def test_a_folder_of_the_other_kind_is_refused_by_name():
    with pytest.raises(RunError, match="is an RL run; this needs a pretraining run"):
        read_config(OLD_RL, PRETRAINING_RUN)
    with pytest.raises(RunError, match="is a pretraining run; this needs an RL run"):
        read_metadata(OLD_PRETRAIN, RL_RUN)


def test_a_missing_file_is_one_run_error(tmp_path):
    with pytest.raises(RunError, match=r"not a pretraining run \(no config.yaml\)"):
        read_config(tmp_path, PRETRAINING_RUN)
    with pytest.raises(RunError, match=r"not an RL run \(no metadata.json\)"):
        read_metadata(tmp_path, RL_RUN)
    (tmp_path / METADATA_FILE).write_text("{")
    with pytest.raises(RunError, match="unreadable"):
        read_metadata(tmp_path, RL_RUN)


def test_write_metadata_keeps_the_start_and_adds_the_versions(tmp_path):
    shutil.copy(OLD_RL / METADATA_FILE, tmp_path / METADATA_FILE)
    started = json.loads((OLD_RL / METADATA_FILE).read_text())["created_at"]
    write_metadata(tmp_path, {"env_steps": 7})
    meta = json.loads((tmp_path / METADATA_FILE).read_text())
    assert set(meta) == {"env_steps", "started_at", "updated_at", "versions"}
    assert meta["started_at"] == started and set(meta["versions"]) == VERSION_KEYS
    (tmp_path / "fresh").mkdir()
    write_metadata(tmp_path / "fresh", {})
    fresh = json.loads((tmp_path / "fresh" / METADATA_FILE).read_text())
    assert fresh["started_at"] == fresh["updated_at"]


def test_metrics_append_and_truncate_by_the_kinds_key(tmp_path):
    append_metrics(tmp_path, {"step": 1, "x": math.nan}, null_nonfinite=True)
    append_metrics(tmp_path, {"step": 2, "x": math.inf}, null_nonfinite=True)
    append_metrics(tmp_path, {"iter": 3, "x": 1.5})
    assert read_metrics(tmp_path) == [
        {"step": 1, "x": None},
        {"step": 2, "x": None},
        {"iter": 3, "x": 1.5},
    ]
    truncate_metrics(tmp_path, RL_RUN, 1)  # a record without the key counts as at 0
    assert read_metrics(tmp_path) == [{"step": 1, "x": None}, {"iter": 3, "x": 1.5}]
    truncate_metrics(tmp_path, PRETRAINING_RUN, 2)
    assert read_metrics(tmp_path) == [{"step": 1, "x": None}]


def test_an_rl_run_resumed_from_an_old_folder_takes_the_one_schema(tmp_path, one_thread):
    """A run whose metadata.json the code before wrote (``created_at``, flat versions)
    resumes, and its metadata.json is rewritten in the current schema, the start kept."""
    config = tiny_rl_config(reward="env", steps=120, seed_steps=40, eval_every=120)
    run = train_sac(config, tmp_path / "run")
    shutil.copy(OLD_RL / METADATA_FILE, run / METADATA_FILE)
    started = json.loads((OLD_RL / METADATA_FILE).read_text())["created_at"]
    train_sac(config.model_copy(update={"steps": 160}), run)
    meta = json.loads((run / METADATA_FILE).read_text())
    assert meta["started_at"] == started and meta["resumed_from"] == 120
    assert meta["env_steps"] == 160 and set(meta["versions"]) == VERSION_KEYS
    assert not {"created_at", "xirl_version", "python", "torch"} & set(meta)
