"""Bad input to the X-MAGICAL envs fails loudly, with messages that say what was wrong."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import xmagical
from xmagical import SweepToTopEnv, XMagicalError


def test_error_type_is_a_value_error():
    assert issubclass(XMagicalError, ValueError)


@pytest.mark.parametrize(
    "env_id",
    [
        "xmagical/SweepToTop-Octopus-State-Allo-Demo-v0",
        "xmagical/SweepToTop-Gripper-State-Allo-TestEverything-v0",
        "xmagical/SweepToTop-Gripper-State-Allo-Demo-v1",
        "SweepToTop-Gripper-State-Allo-Demo-v0",  # without the namespace
    ],
)
def test_unknown_id_raises_a_gymnasium_error(env_id):
    with pytest.raises(gym.error.Error):
        gym.make(env_id)


BAD_ARGS = [
    ("embodiment", "octopus", "gripper, shortstick, mediumstick, longstick"),
    ("observation", "depth", "state, pixels"),
    ("view", "top", "allo, ego"),
    ("variant", "TestEverything", "Demo, TestLayout, TestShape, TestColor, TestDynamics, TestAll"),
]


def _args(field: str, value: str) -> dict[str, str]:
    args = {"embodiment": "gripper", "observation": "state", "view": "allo", "variant": "Demo"}
    args[field] = value
    return args


@pytest.mark.parametrize(("field", "value", "allowed"), BAD_ARGS)
def test_make_env_rejects_unknown_names(field, value, allowed):
    with pytest.raises(XMagicalError) as err:
        xmagical.make_env(**_args(field, value))
    message = str(err.value)
    assert field in message
    assert repr(value) in message
    assert allowed in message


@pytest.mark.parametrize(("field", "value", "allowed"), BAD_ARGS)
def test_env_constructor_rejects_unknown_names(field, value, allowed):
    with pytest.raises(XMagicalError) as err:
        SweepToTopEnv(**_args(field, value))
    message = str(err.value)
    assert field in message
    assert repr(value) in message
    assert allowed in message


@pytest.mark.parametrize(("field", "value", "allowed"), BAD_ARGS)
def test_env_name_rejects_unknown_names(field, value, allowed):
    with pytest.raises(XMagicalError, match=f"unknown {field} {value!r}"):
        xmagical.env_name(**_args(field, value))


@pytest.mark.parametrize("resolution", [8, 0, -64, 64.0, "384"])
def test_bad_resolution(resolution):
    with pytest.raises(XMagicalError, match=r"resolution must be an integer >= 16") as err:
        SweepToTopEnv(resolution=resolution)
    assert repr(resolution) in str(err.value)


def test_bad_render_mode():
    with pytest.raises(XMagicalError, match=r"unknown render_mode 'human'; allowed: rgb_array"):
        SweepToTopEnv(render_mode="human")


def _ready(embodiment: str = "shortstick") -> SweepToTopEnv:
    env = SweepToTopEnv(embodiment=embodiment, variant="Demo")
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    ("embodiment", "action", "shape"),
    [
        ("shortstick", [1.0], "(1,)"),
        ("shortstick", [1.0, 0.0, 0.0], "(3,)"),
        ("gripper", [1.0, 0.0], "(2,)"),
        ("longstick", [[1.0, 0.0]], "(1, 2)"),
        ("longstick", 1.0, "()"),
        ("mediumstick", np.zeros((2, 1)), "(2, 1)"),
    ],
)
def test_wrong_action_shape(embodiment, action, shape):
    env = _ready(embodiment)
    dim = 3 if embodiment == "gripper" else 2
    with pytest.raises(XMagicalError) as err:
        env.step(action)
    message = str(err.value)
    assert f"action for {embodiment} must have shape ({dim},)" in message
    assert f"got {shape}" in message


@pytest.mark.parametrize(
    "action", [[np.nan, 0.0], [0.0, np.inf], np.array([-np.inf, 0.5], np.float32)]
)
def test_non_finite_action(action):
    env = _ready()
    before = env.state_vector()
    with pytest.raises(XMagicalError, match=r"action must be finite, got \["):
        env.step(action)
    # Nothing moved.
    np.testing.assert_array_equal(env.state_vector(), before)


@pytest.mark.parametrize("action", [["a", "b"], None, {"a0": 1}])
def test_non_numeric_action(action):
    env = _ready()
    with pytest.raises(XMagicalError, match=r"action"):
        env.step(action)


def test_step_before_reset():
    env = SweepToTopEnv()
    with pytest.raises(XMagicalError, match=r"call reset\(\) before step\(\)"):
        env.step([0.0, 0.0])
    with pytest.raises(XMagicalError, match=r"call reset\(\) before rendering"):
        env.render_view("allo")
    # Through gymnasium.make, the OrderEnforcing wrapper answers first with its own error.
    wrapped = xmagical.make_env("longstick")
    with pytest.raises(gym.error.ResetNeeded):
        wrapped.step([0.0, 0.0])


def test_render_view_rejects_unknown_view():
    env = _ready()
    with pytest.raises(XMagicalError, match=r"unknown view 'side'; allowed: allo, ego"):
        env.render_view("side")
