"""Stand-in reward models for the RL tests (no test functions here)."""

from __future__ import annotations

import numpy as np


class PositionRedReward:
    """reward = position-weighted mean of the red channel, so moving the robot or the
    debris changes it (a plain mean barely moves: the shapes keep their areas).

    Records every call, so tests can check what frames the reward model saw.
    """

    def __init__(self, render_size: int = 32) -> None:
        self.render_size = render_size
        self.calls: list[np.ndarray] = []

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        frames = np.asarray(frames)
        self.calls.append(frames.copy())
        return reward_of(frames)


def reward_of(frames: np.ndarray) -> np.ndarray:
    """The fake reward of uint8 frames [N, H, W, 3] -> float32 [N]."""
    n, h, w, _ = frames.shape
    weights = np.add.outer(np.arange(h), 2 * np.arange(w)).astype(np.float64) / (h + 2 * w)
    red = frames[..., 0].astype(np.float64) / 255.0
    return (red * weights).mean(axis=(1, 2)).astype(np.float32)
