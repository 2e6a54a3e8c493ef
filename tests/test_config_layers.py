"""Config layers: preset, file, flags and --set merge in order, and bad keys are named."""

from __future__ import annotations

import pytest

from xirl_core.config.layers import (
    apply_sets,
    deep_merge,
    parse_set,
    read_yaml_layer,
    resolve_layers,
)
from xirl_core.config.pretrain import PRETRAIN_PRESETS, PretrainConfig, pretrain_preset
from xirl_core.errors import XirlError


def test_deep_merge_keeps_siblings_and_later_wins():
    base = {"a": {"x": 1, "y": 2}, "b": [1]}
    out = deep_merge(base, {"a": {"y": 3}, "b": [2, 3]})
    assert out == {"a": {"x": 1, "y": 3}, "b": [2, 3]}
    assert base == {"a": {"x": 1, "y": 2}, "b": [1]}  # inputs untouched


@pytest.mark.parametrize(
    ("item", "path", "value"),
    [
        ("train.max_iters=10", ["train", "max_iters"], 10),
        ("optim.lr=1e-4", ["optim", "lr"], 1e-4),
        ("augment.crop.scale=[0.6, 1.0]", ["augment", "crop", "scale"], [0.6, 1.0]),
        ("data.holdout=gripper", ["data", "holdout"], "gripper"),
        ("model.weights=", ["model", "weights"], None),
        ("augment.enabled=false", ["augment", "enabled"], False),
    ],
)
def test_set_values_are_parsed_as_yaml(item, path, value):
    assert parse_set(item) == (path, value)


def test_layers_resolve_in_order_and_sets_win():
    config = resolve_layers(
        PretrainConfig,
        pretrain_preset("paper"),
        {"loss": {"temperature": 0.5}, "train": {"max_iters": 7}},
        sets=["train.max_iters=9", "data.holdout=Gripper"],
    )
    assert config.preset == "paper" and config.model.encoder == "resnet18"
    assert config.loss.temperature == 0.5 and config.train.max_iters == 9
    assert config.data.holdout == "gripper" and config.optim.lr == 1e-5


def test_paper_preset_is_the_reference_table():
    paper = resolve_layers(PretrainConfig, pretrain_preset("paper"))
    assert (paper.data.image_size, paper.data.frames_per_video, paper.data.videos_per_batch) == (
        112,
        40,
        4,
    )
    assert (paper.optim.lr, paper.optim.weight_decay, paper.optim.betas) == (
        1e-5,
        1e-4,
        (0.9, 0.999),
    )
    assert paper.loss.temperature == 1.0 and paper.train.max_iters == 4000
    assert paper.augment.crop.scale == (0.8, 1.0) and paper.model.init == "imagenet"
    small = resolve_layers(PretrainConfig, pretrain_preset("cpu-small"))
    assert small.preset == "cpu-small" and small.model_dump(
        exclude={"preset"}
    ) == PretrainConfig().model_dump(exclude={"preset"})
    cpu = resolve_layers(PretrainConfig, pretrain_preset("cpu"))
    assert (cpu.model.encoder, cpu.model.init, cpu.data.image_size) == ("resnet18", "random", 112)
    assert cpu.data.short_videos == "pad" and cpu.loss.temperature == 0.1
    # the rest is the small CNN's training recipe
    assert cpu.model_dump(exclude={"preset", "model", "data"}) == small.model_dump(
        exclude={"preset", "model", "data"}
    )
    assert set(PRETRAIN_PRESETS) == {"paper", "cpu", "cpu-small"}


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["loss.temp=1"], "unknown setting 'loss.temp'; keys at loss: loss_type"),
        (["nope=1"], "unknown setting 'nope'; keys at the top level: algo, preset, data"),
        (["algo.x=1"], "unknown setting 'algo.x': algo has no sub-keys"),
        (["loss"], "--set expects key=value"),
        ([".a=1"], "--set expects key=value"),
    ],
)
def test_bad_keys_are_named(sets, message):
    with pytest.raises(XirlError, match=message):
        apply_sets(PretrainConfig, {}, sets)


def test_yaml_layer_errors(tmp_path):
    with pytest.raises(XirlError, match="config file not found"):
        read_yaml_layer(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(XirlError, match="must be a mapping of settings, got list"):
        read_yaml_layer(tmp_path / "list.yaml")
    (tmp_path / "bad.yaml").write_text("a: [1,\n")
    with pytest.raises(XirlError, match="cannot read config"):
        read_yaml_layer(tmp_path / "bad.yaml")
    (tmp_path / "empty.yaml").write_text("")
    assert read_yaml_layer(tmp_path / "empty.yaml") == {}
    with pytest.raises(XirlError, match="unknown preset 'gpu'"):
        pretrain_preset("gpu")


def test_flag_layer_nests_dotted_keys_and_leaves_out_unset_flags():
    from xirl_core.config.layers import flag_layer

    layer = flag_layer({"data.root": "d", "data.holdout": None, "train.max_iters": 5, "algo": None})
    assert layer == {"data": {"root": "d"}, "train": {"max_iters": 5}}
    assert flag_layer({"seed": 0, "device": None}) == {"seed": 0}  # 0 is a value, not unset


def test_a_config_file_naming_the_algorithm_gets_its_preset_values(tmp_path):
    """The preset is chosen after the file is read: a file with algo: tcn gets TCN's own
    preset values (40 frames per video), as --algo tcn would."""
    from xirl_cli.commands.pretrain import resolve_config

    file = tmp_path / "tcn.yaml"
    file.write_text("algo: tcn\n")
    by_file = resolve_config("cpu", file, {}, [], None)
    by_flag = resolve_config("cpu", None, {"algo": "tcn"}, [], None)
    assert by_file.algo == by_flag.algo == "tcn"
    assert by_file.data.frames_per_video == by_flag.data.frames_per_video == 40
    assert resolve_config("cpu", None, {}, [], None).data.frames_per_video != 40


def test_rl_presets_are_layers_over_the_defaults():
    """Both presets are plain layers (no model instances): cpu changes the run's
    settings only, paper the SAC networks too; both take the paper's step budget."""
    from xirl_core.config.rl import PAPER_STEPS, RL_PRESETS, RLConfig, SACConfig, rl_preset

    assert all(isinstance(RL_PRESETS[name], dict) for name in RL_PRESETS.names())
    cpu, paper = rl_preset("cpu", "gripper"), rl_preset("paper", "gripper")
    assert cpu.sac == SACConfig() and cpu.updates_per_step == 1.0 and cpu.eval_episodes == 20
    small = rl_preset("cpu-small", "gripper")
    assert small.updates_per_step == 0.5 and small.model_dump(
        exclude={"preset", "updates_per_step"}
    ) == cpu.model_dump(exclude={"preset", "updates_per_step"})
    assert paper.sac.hidden_sizes == [1024, 1024] and paper.sac.batch_size == 1024
    assert paper.updates_per_step == RLConfig.model_fields["updates_per_step"].default
    assert cpu.steps == paper.steps == PAPER_STEPS["gripper"]
