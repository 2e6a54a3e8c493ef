"""Video sampler (distinct, mixed embodiments) and the frame-sampler registry."""

from __future__ import annotations

import numpy as np
import pytest

from xirl_core.data.samplers import (
    FRAME_SAMPLERS,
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


def test_same_seed_same_frames():
    s = make_frame_sampler("uniform")
    a = s.sample([30, 40], 8, np.random.default_rng(5))
    b = s.sample([30, 40], 8, np.random.default_rng(5))
    assert np.array_equal(a, b)


def test_unknown_sampler_and_bad_counts():
    with pytest.raises(XirlError, match="unknown frame sampler 'nope'; known: uniform"):
        make_frame_sampler("nope")
    with pytest.raises(XirlError, match="frames per video must be >= 1"):
        make_frame_sampler("uniform").sample([5], 0, np.random.default_rng(0))
