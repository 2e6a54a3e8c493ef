"""Batched rewards: every stored transition gets the reward of its own next frame.

The reference computed learned rewards in batches inside its buffer and dropped about
one transition in 65 (docs/design/rl.md, "Learned rewards"). Here a run crosses many
episode ends with several envs; then each env's episodes are replayed alone, with the
actions stored in the buffer, and every stored (obs, action, reward, next_obs,
terminated) must match that replay: the frame the reward model saw is the render of
s_{t+1} before any reset.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from test_rl_fakes import PositionRedReward, reward_of

from xirl_core.config.rl import RLConfig
from xirl_core.errors import XirlError
from xirl_core.rl import (
    Collector,
    EnvBatch,
    LearnedReward,
    ReplayBuffer,
    make_reward_source,
    make_rl_env,
    train_sac,
)
from xirl_core.rl.checkpoint import load_checkpoint
from xirl_core.rl.seeding import derive_seed

NUM_ENVS, HORIZON, STEPS = 3, 7, 3 * 40  # 40 steps per env: 5 episode ends each
TINY_SAC = {"hidden_sizes": [16], "batch_size": 16}


@pytest.fixture(scope="module")
def learned_run(tmp_path_factory):
    model = PositionRedReward(render_size=32)
    config = RLConfig(
        embodiment="shortstick",
        reward="learned",
        steps=STEPS,
        seed_steps=STEPS // 2,  # random actions, then the policy's
        num_envs=NUM_ENVS,
        max_episode_steps=HORIZON,
        eval_every=10 * STEPS,
        eval_episodes=1,
        log_every=30,
        checkpoint_every=10 * STEPS,
        seed=5,
        sac=TINY_SAC,
    )
    out = train_sac(config, tmp_path_factory.mktemp("rl") / "run", reward_model=model)
    restored = load_checkpoint(out / "checkpoints")
    return config, model, restored.state, restored.buffer


def replay(config: RLConfig, buffer: ReplayBuffer, env_index: int):
    """Env ``env_index``'s transitions, re-run alone from its seed and stored actions."""
    env = make_rl_env(config.embodiment, frame_stack=config.frame_stack, max_episode_steps=HORIZON)
    obs, _ = env.reset(seed=derive_seed(config.seed, "train_env", env_index, 0))
    out = []
    for row in range(env_index, buffer.size, NUM_ENVS):
        action = buffer.arrays["actions"][row]
        next_obs, _, terminated, truncated, _ = env.step(action)
        frame = env.unwrapped.render_view("allo", resolution=32)
        out.append((row, obs, next_obs, frame, terminated, truncated))
        obs = env.reset()[0] if terminated or truncated else next_obs
        if terminated or truncated:
            out[-1] += (env.unwrapped.render_view("allo", resolution=32),)
    return out


def test_no_transition_is_lost(learned_run):
    config, model, state, buffer = learned_run
    assert state["progress"]["env_steps"] == STEPS
    assert buffer.size == buffer.added == STEPS
    # One reward-model call per step of all envs, with one frame per env.
    assert len(model.calls) == STEPS // NUM_ENVS
    assert all(c.shape == (NUM_ENVS, 32, 32, 3) for c in model.calls)


def test_every_stored_reward_is_the_model_on_that_transitions_own_next_frame(learned_run):
    config, model, _, buffer = learned_run
    seen = np.concatenate(model.calls)  # frames in call order, env order within a call
    a = buffer.arrays
    episode_ends = 0
    for i in range(NUM_ENVS):
        for row, obs, next_obs, frame, _terminated, truncated, *reset_frame in replay(
            config, buffer, i
        ):
            np.testing.assert_array_equal(a["obs"][row], obs)
            np.testing.assert_array_equal(a["next_obs"][row], next_obs)
            np.testing.assert_array_equal(seen[row], frame)
            assert a["rewards"][row] == reward_of(frame[None])[0]
            if truncated:
                episode_ends += 1
                # The test is sensitive to an off-by-one: the episode's last frame and
                # the next episode's first one differ, and so do their rewards.
                assert not np.array_equal(frame, reset_frame[0])
                assert reward_of(frame[None])[0] != reward_of(reset_frame[0][None])[0]
    assert episode_ends == NUM_ENVS * (STEPS // NUM_ENVS // HORIZON)


def test_time_limit_ends_are_stored_as_not_terminated(learned_run):
    _, _, _, buffer = learned_run
    # SweepToTop never terminates; its many truncations must keep bootstrapping.
    assert not buffer.arrays["terminated"][: buffer.size].any()


def test_collector_reports_episode_ends_with_their_returns():
    model = PositionRedReward(render_size=16)
    source = make_reward_source("learned+env", model, env_weight=2.0)
    envs = EnvBatch([make_rl_env("longstick", max_episode_steps=4) for _ in range(2)])
    collector = Collector(envs, source)
    collector.reset([0, 1])
    rewards, ends = [], []
    for _ in range(8):
        trans, ended = collector.step(np.zeros((2, 2), np.float32))
        rewards.append(trans.rewards)
        ends += ended
        assert trans.truncated.tolist() == [len(rewards) % 4 == 0] * 2
    assert [e.env_index for e in ends] == [0, 1, 0, 1]
    assert all(e.length == 4 for e in ends)
    sums = np.add.reduceat(np.stack(rewards), [0, 4], axis=0)  # [episode, env]
    np.testing.assert_allclose([e.episode_return for e in ends], sums.reshape(-1), rtol=1e-6)


def test_learned_kinds_need_a_model():
    with pytest.raises(XirlError, match="reward kind 'learned' needs a reward model"):
        make_reward_source("learned", None)
    with pytest.raises(XirlError, match="unknown reward kind 'nope'; known: env, learned"):
        make_reward_source("nope")


def test_a_reward_model_of_the_wrong_shape_is_refused():
    class Bad:
        render_size = 16

        def __call__(self, frames):
            return np.zeros(len(frames) + 1, np.float32)

    source = LearnedReward(Bad())
    with pytest.raises(XirlError, match=r"returned shape \(3,\) for 2 frames; expected \(2,\)"):
        source(np.zeros(2, np.float32), np.zeros((2, 16, 16, 3), np.uint8))
    with pytest.raises(XirlError, match="must be callable, got object"):
        LearnedReward(object())


@pytest.mark.parametrize(("size", "ok"), [(64, 64), ((112, 112), 112), ([32, 32], 32)])
def test_render_size_may_be_an_int_or_a_square_pair(size, ok):
    model = PositionRedReward()
    model.render_size = size
    assert LearnedReward(model).render_size == ok


@pytest.mark.parametrize("size", [None, 8, (64, 48), "64", True])
def test_render_size_that_the_env_cannot_render_is_refused(size):
    model = PositionRedReward()
    model.render_size = size
    with pytest.raises(
        XirlError, match=r"render_size: an integer >= 16 .*got " + re.escape(repr(size))
    ):
        LearnedReward(model)
