"""RLConfig / SACConfig: defaults, presets, YAML round trip, and errors that name the key,
the value and what is allowed."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from xirl_core.config.rl import PAPER_STEPS, RLConfig, SACConfig, rl_preset


def test_defaults_and_yaml_round_trip():
    config = RLConfig(embodiment="MediumStick", reward="Learned+Env")
    assert config.embodiment == "mediumstick" and config.reward == "learned+env"
    assert config.sac.hidden_sizes == [256, 256] and config.sac.lr == 3e-4
    assert (config.frame_stack, config.seed_steps, config.steps) == (3, 5000, 100_000)
    assert RLConfig.from_yaml(config.to_yaml()) == config


def test_every_field_has_a_description():
    for model in (RLConfig, SACConfig):
        missing = [n for n, f in model.model_fields.items() if not f.description]
        assert not missing, (model.__name__, missing)


def test_paper_preset():
    config = rl_preset("paper", "gripper", seed=3)
    assert config.sac.hidden_sizes == [1024, 1024] and config.sac.batch_size == 1024
    assert config.sac.lr == 1e-4 and config.eval_episodes == 50
    assert config.steps == PAPER_STEPS["gripper"] == 500_000 and config.seed == 3
    assert rl_preset("cpu", "longstick").sac == SACConfig()
    assert rl_preset("cpu", "longstick").steps == 75_000
    assert rl_preset("cpu", "mediumstick").steps == 250_000


@pytest.mark.parametrize(
    ("fields", "pattern"),
    [
        ({"embodiment": "tank"}, r"embodiment\n.*unknown embodiment 'tank'; known: gripper, "),
        (
            {"reward": "goal"},
            r"reward\n.*unknown reward kind 'goal'; known: env, learned, learned\+env, "
            "debris_height",
        ),
        ({"num_envs": 0}, r"num_envs\n.*greater than or equal to 1"),
        (
            {"device": "tpu"},
            r"device\n.*Input should be 'cpu', 'cuda' or 'auto'.*input_value='tpu'",
        ),
        ({"frame_stak": 3}, r"frame_stak\n.*Extra inputs are not permitted"),
        ({"sac": {"hidden_sizes": []}}, r"sac\.hidden_sizes\n.*non-empty list of layer widths"),
        ({"sac": {"hidden_sizes": "256,x"}}, r"sac\.hidden_sizes\n.*must be integers"),
        ({"sac": {"log_std_min": 2.0}}, r"log_std_min \(2\.0\) must be below log_std_max"),
        ({"sac": {"discount": 1.5}}, r"sac\.discount\n.*less than or equal to 1"),
    ],
)
def test_bad_values_name_the_key_the_value_and_what_is_allowed(fields, pattern):
    with pytest.raises(ValidationError, match=pattern):
        RLConfig(**{"embodiment": "longstick", **fields})


def test_embodiment_is_required():
    with pytest.raises(ValidationError, match=r"embodiment\n\s+Field required"):
        RLConfig()


def test_hidden_sizes_accept_a_comma_separated_string():
    assert SACConfig(hidden_sizes="64, 32").hidden_sizes == [64, 32]
