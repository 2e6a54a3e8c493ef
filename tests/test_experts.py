"""The scripted experts: success, body-specific strategies visible in the data, noise."""

from __future__ import annotations

import numpy as np
import pytest

import xmagical
from xmagical.experts import DEFAULT_NOISE, make_policy
from xmagical.experts.rollouts import HORIZON
from xmagical.experts.rollouts import rollout as expert_rollout

SEEDS = 200


def rollout(embodiment: str, seed: int, noise: float = DEFAULT_NOISE) -> dict:
    return vars(expert_rollout(embodiment, seed, noise))


@pytest.fixture(scope="module")
def runs() -> dict[str, list[dict]]:
    return {e: [rollout(e, s) for s in range(SEEDS)] for e in xmagical.EMBODIMENT_NAMES}


@pytest.mark.slow  # statistics of 200 rollouts per body (the runs fixture)
@pytest.mark.parametrize("embodiment", xmagical.EMBODIMENT_NAMES)
def test_expert_solves_testlayout_95_percent(runs, embodiment):
    rate = np.mean([r["length"] is not None for r in runs[embodiment]])
    assert rate >= 0.95, f"{embodiment}: {rate:.3f}"


def _lengths(runs, embodiment) -> np.ndarray:
    return np.array([r["length"] for r in runs[embodiment] if r["length"] is not None])


@pytest.mark.slow
def test_lengths_keep_the_papers_order_and_spread(runs):
    means = {e: _lengths(runs, e).mean() for e in runs}
    assert min(means, key=means.get) == "longstick", means
    assert means["gripper"] >= 2 * means["longstick"], means
    for e in runs:
        lengths = _lengths(runs, e)
        assert lengths.std() >= 0.25 * lengths.mean(), (e, lengths.mean(), lengths.std())


@pytest.mark.slow
def test_longstick_sweeps_debris_in_together(runs):
    def together(r):
        steps = sorted(t for t in r["entered"] if t is not None)
        return len(steps) >= 2 and min(np.diff(steps)) <= 3

    share = np.mean([together(r) for r in runs["longstick"] if r["length"] is not None])
    assert share > 0.5, share


@pytest.mark.slow
def test_sticks_push_one_or_two_at_a_time(runs):
    for e in ("shortstick", "mediumstick"):
        all_three = [
            r["length"] is not None and max(r["entered"]) - min(r["entered"]) <= 3 for r in runs[e]
        ]
        assert np.mean(all_three) < 0.1, e


@pytest.mark.slow
def test_gripper_carries_blocks_with_closed_fingers(runs):
    moving = sum(r["moving"] for r in runs["gripper"])
    closed = sum(r["moving_closed"] for r in runs["gripper"])
    assert moving > 0
    assert closed / moving >= 0.8, closed / moving


@pytest.mark.parametrize("embodiment", xmagical.EMBODIMENT_NAMES)
def test_noise_free_expert_is_deterministic(embodiment):
    a = rollout(embodiment, 3, noise=0.0)
    b = rollout(embodiment, 3, noise=0.0)
    np.testing.assert_array_equal(a["actions"], b["actions"])
    assert a["length"] == b["length"]


def test_noise_makes_demos_differ_but_is_seeded():
    a = rollout("mediumstick", 5)
    b = rollout("mediumstick", 5)
    clean = rollout("mediumstick", 5, noise=0.0)
    np.testing.assert_array_equal(a["actions"], b["actions"])
    n = min(len(a["actions"]), len(clean["actions"]))
    assert not np.array_equal(a["actions"][:n], clean["actions"][:n])


def test_bad_noise_and_policy_names_are_refused():
    with pytest.raises(xmagical.XMagicalError, match="noise must be in"):
        make_policy("scripted", "gripper", noise=1.5)
    with pytest.raises(xmagical.XMagicalError, match="allowed: scripted, random"):
        make_policy("oracle", "gripper")
    with pytest.raises(xmagical.XMagicalError, match="no expert for embodiment 'tripod'"):
        make_policy("scripted", "tripod")


@pytest.mark.parametrize("embodiment", xmagical.EMBODIMENT_NAMES)
def test_expert_keeps_acting_after_the_task_is_solved(embodiment):
    env = xmagical.make_env(embodiment, max_episode_steps=HORIZON)
    policy = make_policy("scripted", embodiment, 0.0)
    env.reset(seed=0)
    policy.reset(env.unwrapped, np.random.default_rng(0))
    solved_for = 0
    for _ in range(HORIZON):
        _, reward, _, truncated, _ = env.step(policy.act(env.unwrapped))
        solved_for += reward == 1.0
        if solved_for == 5 or truncated:
            break
    assert solved_for == 5
