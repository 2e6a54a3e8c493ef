"""Video sampler (distinct, mixed embodiments) and the frame samplers of the registry:
uniform (TCC), window (TCN), strided (LIFS) and goal (goal classifier)."""

from __future__ import annotations

import numpy as np
import pytest

from xirl_core.data.samplers import (
    FRAME_SAMPLERS,
    GOAL_FRAMES,
    UniformFrameSampler,
    make_frame_sampler,
    sample_videos,
)
from xirl_core.errors import XirlError


def test_videos_are_distinct_and_mix_the_pool():
    rng = np.random.default_rng(0)
    owners = np.repeat([0, 1, 2], 10)  # 30 videos of 3 embodiments
    mixed = 0
    for _ in range(200):
        batch = sample_videos(30, 4, rng)
        assert len(set(batch.tolist())) == 4 and batch.min() >= 0 and batch.max() < 30
        mixed += len(set(owners[batch])) > 1
    assert mixed > 190
    counts = np.bincount(np.concatenate([sample_videos(30, 4, rng) for _ in range(3000)]))
    assert counts.min() > 0.8 * counts.mean()  # uniform over videos


def test_video_sampler_refuses_a_too_small_pool():
    with pytest.raises(XirlError, match="a batch of 5 distinct videos needs at least 5 videos"):
        sample_videos(3, 5, np.random.default_rng(0))


def test_uniform_sorted_distinct_in_range():
    sampler = make_frame_sampler("uniform")
    assert isinstance(sampler, UniformFrameSampler) and "uniform" in FRAME_SAMPLERS
    rng = np.random.default_rng(1)
    idx = sampler.sample([50, 80, 40], 10, rng)
    assert idx.shape == (3, 10) and idx.dtype == np.int64
    for row, n in zip(idx, [50, 80, 40], strict=True):
        assert np.all(np.diff(row) > 0) and row[0] >= 0 and row[-1] < n


def test_short_video_sets_t_for_the_batch_and_gives_all_its_frames():
    idx = make_frame_sampler("uniform").sample([50, 6, 40], 10, np.random.default_rng(2))
    assert idx.shape == (3, 6)
    assert idx[1].tolist() == list(range(6))
    assert all(len(set(row.tolist())) == 6 for row in idx)


@pytest.mark.parametrize("name", list(FRAME_SAMPLERS))
def test_pad_keeps_t_for_the_batch_and_repeats_a_short_videos_last_frame(name):
    idx = make_frame_sampler(name, "pad").sample([50, 6, 40], 10, np.random.default_rng(2))
    assert idx.shape == (3, 10)
    assert idx[1].tolist() == [0, 1, 2, 3, 4, 5, 5, 5, 5, 5]
    for row, n in ((idx[0], 50), (idx[2], 40)):  # the long videos: the sampler's own T
        assert len(set(row.tolist())) == 10 and row.min() >= 0 and row.max() < n
    with pytest.raises(XirlError, match="unknown short-video rule 'grow'; known: cut, pad"):
        make_frame_sampler(name, "grow")


def test_same_seed_same_frames():
    s = make_frame_sampler("uniform")
    a = s.sample([30, 40], 8, np.random.default_rng(5))
    b = s.sample([30, 40], 8, np.random.default_rng(5))
    assert np.array_equal(a, b)


def test_unknown_sampler_and_bad_counts():
    with pytest.raises(
        XirlError, match="unknown frame sampler 'nope'; known: uniform, window, strided, goal"
    ):
        make_frame_sampler("nope")
    with pytest.raises(XirlError, match="frames per video must be >= 1"):
        make_frame_sampler("uniform").sample([5], 0, np.random.default_rng(0))


def test_window_is_one_contiguous_run_at_a_random_start():
    sampler = make_frame_sampler("window")
    rng = np.random.default_rng(3)
    starts = []
    for _ in range(300):
        idx = sampler.sample([50, 12], 10, rng)
        assert idx.shape == (2, 10)
        for row, n in zip(idx, [50, 12], strict=True):
            assert np.array_equal(np.diff(row), np.ones(9)) and 0 <= row[0] and row[-1] < n
        starts.append(idx[0, 0])
    assert set(starts) == set(range(41))  # every start of a 50-frame video, 0 .. 50 - 10
    short = sampler.sample([50, 6], 10, rng)  # the short video sets T' = 6: all its frames
    assert short.shape == (2, 6) and short[1].tolist() == list(range(6))


def test_strided_frames_are_evenly_spaced_and_time_aligned():
    sampler = make_frame_sampler("strided")
    idx = sampler.sample([21, 41, 5], 5, np.random.default_rng(0))
    assert idx.tolist() == [[0, 5, 10, 15, 20], [0, 10, 20, 30, 40], [0, 1, 2, 3, 4]]
    state = np.random.default_rng(7)
    before = state.bit_generator.state
    assert sampler.sample([30, 19], 15, state).shape == (2, 15)
    assert state.bit_generator.state == before  # draws nothing: the same frames every time
    for n in (15, 16, 29, 100):  # distinct and sorted whatever the length
        row = sampler.sample([n], 15, state)[0]
        assert np.all(np.diff(row) > 0) and row[0] == 0 and row[-1] == n - 1


def test_goal_frame_first_then_earlier_sorted_frames():
    sampler = make_frame_sampler("goal")
    rng = np.random.default_rng(4)
    goals = []
    for _ in range(400):
        idx = sampler.sample([40, 30], 15, rng)
        for row, n in zip(idx, [40, 30], strict=True):
            goal, before = row[0], row[1:]
            assert n - GOAL_FRAMES <= goal <= n - 1
            assert len(set(before.tolist())) == 14 and np.all(np.diff(before) > 0)
            assert before.max() < goal
        goals.append(idx[0, 0])
    assert set(goals) == {35, 36, 37, 38, 39}  # one of the last 5, each drawn
    exact = sampler.sample([15, 40], 15, rng)  # a video of exactly T frames
    assert exact[0].tolist() == [14, *range(14)]
