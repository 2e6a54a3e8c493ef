"""``--help`` in one style across commands: each default stated once, as "(default: X)",
the preset's defaults shown and said to be the preset's, no value type on a flag, one
--device, and each command saying how it resumes."""

from __future__ import annotations

import pytest
import typer.main
from test_cli_reference import command_paths
from typer.testing import CliRunner

from xirl_cli import reference
from xirl_cli.commands.pretrain import preset_iterations
from xirl_cli.commands.train_rl import preset_episodes, preset_steps
from xirl_cli.main import app
from xirl_cli.options import DEFAULT_MARK, DEVICE_HELP, reflowed
from xirl_core.config.pretrain import PretrainConfig, pretrain_preset
from xirl_core.config.rl import PAPER_STEPS, RLConfig, rl_preset_layer

PATHS = [p.split()[1:] for p in command_paths(app) if p != "xirl"]


def options_of(path: list[str]) -> dict[str, object]:
    """The options of command ``path`` (["visualize", "reward"]), as typer builds them."""
    command = typer.main.get_command(app)
    ctx = reference.root_context(command, "xirl")
    for name in path:
        command = command.get_command(ctx, name)
        ctx = type(ctx)(command, info_name=name, parent=ctx)
    return {p.opts[0]: p for p in command.params if p.param_type_name == "option"}


@pytest.mark.parametrize("path", PATHS, ids=" ".join)
def test_help_states_each_default_once_and_no_flag_type(path):
    shown = CliRunner().invoke(app, [*path, "--help"])
    assert shown.exit_code == 0, shown.output
    for other_style in ("[default:", "<bool>", "<list[str]>"):
        assert other_style not in shown.output, (path, other_style)
    for name, option in options_of(path).items():
        if option.is_flag or option.default is None or callable(option.default):
            continue
        assert (option.help or "").count(DEFAULT_MARK) == 1, (path, name, option.help)


def test_one_device_option_everywhere():
    helps = {
        " ".join(path): options_of(path)["--device"].help
        for path in PATHS
        if "--device" in options_of(path)
    }
    assert len(helps) >= 6, helps  # pretrain, train-rl, embed-goal, eval-alignment, 3 figures
    assert set(helps.values()) == {DEVICE_HELP} and "(default: auto)" in DEVICE_HELP
    defaults = {options_of(p.split())["--device"].default for p in helps}
    assert defaults <= {"auto", None}  # None: pretrain and train-rl leave it to the config


def test_the_presets_defaults_are_shown_as_the_presets_give_them():
    for name in ("cpu", "cpu-small", "paper"):
        iters = PretrainConfig.model_validate(pretrain_preset(name, "tcc")).train.max_iters
        assert f"{name} {iters}" in preset_iterations()
        rl = {emb: RLConfig.model_validate(rl_preset_layer(name, emb)) for emb in PAPER_STEPS}
        assert all(f"{emb} {c.steps}" in preset_steps() for emb, c in rl.items())
        assert f"{name} {rl['gripper'].eval_episodes}" in preset_episodes()
    for path, flag in ((["pretrain"], "--max-iters"), (["train-rl"], "--steps")):
        assert "(default: the preset's" in options_of(path)[flag].help


@pytest.mark.parametrize(
    ("command", "says"),
    [
        ("pretrain", "--resume --out RUN continues it"),
        ("train-rl", "--resume --out RUN continues it"),
        ("collect", "Resumes by itself"),
        ("sweep", "Resumes by itself"),
    ],
)
def test_each_command_says_how_it_resumes(command, says):
    shown = CliRunner().invoke(app, [command, "--help"], terminal_width=200)
    assert says in " ".join(shown.output.split())


def test_name_lists_in_help_come_from_the_registries():
    """Every member of a registry is named where the help lists the choices, so adding
    one (an algorithm, an encoder, a reward kind) updates the help."""
    from xirl_core.algos import ALGORITHMS
    from xirl_core.config.fields import EMBODIMENTS
    from xirl_core.config.pretrain import PRETRAIN_PRESETS, ModelConfig
    from xirl_core.config.rl import RL_PRESETS
    from xirl_core.models.encoders import ENCODERS
    from xirl_core.reward.distances import DISTANCES
    from xirl_core.rl.rewards import REWARDS
    from xirl_core.sweep.backends import BACKENDS
    from xmagical.experts import POLICIES

    def help_of(path: list[str], option: str) -> str:
        return options_of(path)[option].help or ""

    lists = [
        (PretrainConfig.model_fields["algo"].description, ALGORITHMS),
        (help_of(["pretrain"], "--algo"), ALGORITHMS),
        (help_of(["train-rl"], "--reward"), ALGORITHMS.primary_names()),
        (help_of(["train-rl"], "--reward"), ("env", "debris_height")),
        (ModelConfig.model_fields["encoder"].description, ENCODERS),
        (RLConfig.model_fields["reward"].description, REWARDS),
        (help_of(["pretrain"], "--preset"), PRETRAIN_PRESETS),
        (help_of(["train-rl"], "--preset"), RL_PRESETS),
        (help_of(["train-rl"], "--embodiment"), EMBODIMENTS),
        (help_of(["collect"], "--embodiments"), EMBODIMENTS),
        (help_of(["collect"], "--policy"), POLICIES),
        (help_of(["embed-goal"], "--distance"), DISTANCES),
        (help_of(["sweep"], "--backend"), BACKENDS),
    ]
    for text, names in lists:
        for name in names:
            assert name in text, (name, text)


def test_reflowed_joins_a_paragraphs_lines_and_keeps_marked_ones():
    text = "First line\nwraps.\n\nSecond para\nwraps too.\n\n\b\nkeep\nthese\n\fhidden\nlines"
    assert reflowed(text) == (
        "First line wraps.\n\nSecond para wraps too.\n\n\b\nkeep\nthese\n\fhidden\nlines"
    )


@pytest.mark.parametrize("path", PATHS, ids=" ".join)
def test_help_paragraphs_wrap_at_the_terminal_not_at_the_source(path):
    """At 80 columns, typer kept a docstring's source line breaks after its first
    paragraph, so lines ended after a word ("... makes the" / "missing ones ...")."""
    shown = CliRunner().invoke(app, [*path, "--help"], terminal_width=80)
    assert shown.exit_code == 0, shown.output
    prose = shown.output.split("╭")[0].splitlines()[3:]  # after the usage line
    for line, following in zip(prose, prose[1:], strict=False):
        if line.strip() and following.strip():
            assert len(line.rstrip()) > 60, (path, line, following)
