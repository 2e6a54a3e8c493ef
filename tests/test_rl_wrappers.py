"""The RL wrappers: StackStates (shape and content at reset and after steps) and the
hand-made debris-height reward."""

from __future__ import annotations

import numpy as np
import pytest

import xmagical
from xirl_core.rl import DebrisHeightReward, StackStates, debris_height, make_rl_env
from xirl_core.rl.rewards import DebrisHeight


def raw_state(env) -> np.ndarray:
    return env.unwrapped.state_vector()


@pytest.mark.parametrize(("embodiment", "dim"), [("mediumstick", 48), ("gripper", 51)])
def test_stacked_observation_has_k_times_the_state_dims(embodiment, dim):
    env = make_rl_env(embodiment, frame_stack=3)
    assert env.observation_space.shape == (dim,)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (dim,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)


def test_reset_repeats_the_first_state_and_steps_shift_the_stack():
    env = StackStates(xmagical.make_env("longstick", "state", "allo", "TestLayout"), 3)
    obs, _ = env.reset(seed=1)
    s0 = raw_state(env)
    np.testing.assert_array_equal(obs, np.concatenate([s0, s0, s0]))
    states = [s0]
    action = np.array([0.6, 0.2], np.float32)
    for _ in range(4):
        obs, *_ = env.step(action)
        states.append(raw_state(env))
        np.testing.assert_array_equal(obs, np.concatenate(([s0, s0] + states)[-3:]))
    assert not np.array_equal(states[-1], states[-2])  # the states really moved
    obs, _ = env.reset(seed=2)
    s_new = raw_state(env)
    np.testing.assert_array_equal(obs, np.tile(s_new, 3))


def test_stack_of_one_is_the_state_itself():
    env = StackStates(xmagical.make_env("shortstick", "state"), 1)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, raw_state(env))


def test_stack_refuses_a_bad_k():
    with pytest.raises(ValueError, match="k must be an integer >= 1, got 0"):
        StackStates(xmagical.make_env("shortstick", "state"), 0)


def test_debris_height_reward_is_the_mean_debris_y_of_the_next_state():
    env = DebrisHeightReward(xmagical.make_env("mediumstick", "state"))
    env.reset(seed=3)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], np.float32))
        assert reward == pytest.approx(np.mean([obs[3], obs[5], obs[7]]), abs=1e-6)
        assert "eval_score" in info and not terminated and not truncated


def test_debris_height_source_wraps_under_the_stack():
    env = make_rl_env("mediumstick", reward=DebrisHeight())
    env.reset(seed=0)
    obs, reward, *_ = env.step(np.zeros(2, np.float32))
    # The newest state is the last block of the stack.
    assert reward == pytest.approx(float(debris_height(obs[-16:])), abs=1e-6)


def test_debris_height_of_a_batch():
    states = np.zeros((2, 16), np.float32)
    states[1, [3, 5, 7]] = [0.3, 0.6, 0.9]
    np.testing.assert_allclose(debris_height(states), [0.0, 0.6], atol=1e-6)
