"""The reward check's correlations and its rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from xirl_core.evaluation.reward_check import ScoredFrames, correlations, noisy_rollouts


def _item(values: np.ndarray, progress: np.ndarray) -> ScoredFrames:
    frames = np.repeat(values.astype(np.uint8)[:, None, None, None], 4, axis=1)
    frames = np.repeat(np.repeat(frames, 4, axis=2), 3, axis=3)
    return ScoredFrames(frames, progress.astype(np.float32), progress.astype(np.float32) * 2)


def mean_pixel(frames: np.ndarray) -> np.ndarray:
    return frames.reshape(len(frames), -1).mean(axis=1)


def test_a_reward_that_ranks_like_progress_scores_one():
    a = _item(np.array([10, 20, 30, 40]), np.array([0, 1 / 3, 2 / 3, 1]))
    b = _item(np.array([5, 15, 25]), np.array([0, 0, 1 / 3]))
    out = correlations(mean_pixel, [a, b], batch=2)
    assert out["frames"] == 7 and out["videos"] == 2
    # b ties its first two heights: its rho is cos(30 deg); a ranks perfectly.
    assert out["per_video/height"] == pytest.approx((1 + np.sqrt(3) / 2) / 2)
    assert out["pooled/progress"] > 0.8


def test_an_inverted_reward_scores_minus_one_and_flat_progress_is_skipped():
    a = _item(np.array([40, 30, 20, 10]), np.array([0, 1 / 3, 2 / 3, 1]))
    flat = _item(np.array([1, 2, 3]), np.array([0, 0, 0]))
    out = correlations(mean_pixel, [a, flat])
    assert out["per_video/progress"] == pytest.approx(-1.0)  # the flat video is left out


def test_noisy_rollouts_are_partial_and_scored():
    items = noisy_rollouts("longstick", episodes=4, image_size=32, seed=1)
    assert len(items) == 4
    for item in items:
        n = len(item.frames)
        assert item.frames.shape == (n, 32, 32, 3) and item.frames.dtype == np.uint8
        assert item.progress.shape == item.height.shape == (n,)
        assert set(np.round(item.progress * 3).astype(int)) <= {0, 1, 2, 3}
        assert 2 <= n <= 51  # cut between a quarter of the 50-step horizon and its end
    again = noisy_rollouts("longstick", episodes=4, image_size=32, seed=1)
    np.testing.assert_array_equal(items[2].frames, again[2].frames)
