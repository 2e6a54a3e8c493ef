"""Gymnasium wrappers of the RL envs; each changes one thing and is named for it.

- ``StackStates``: the observation becomes the last k state vectors, concatenated.
- ``DebrisHeightReward``: the reward becomes the mean debris height (a hand-made
  dense reward, a reference point between the sparse and the learned rewards).

The learned reward is no wrapper: it is computed for all training envs in one call
of the reward model (``xirl_core.rl.collector``).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np

# Indices of the debris y coordinates in SweepToTop's state vector (x, y of debris 1-3
# at 2..7; xmagical/sweep_to_top.py).
DEBRIS_Y = (3, 5, 7)


class StackStates(gym.ObservationWrapper):
    """Observation = the last ``k`` state vectors concatenated, oldest first (paper: k=3).

    gymnasium's ``FrameStackObservation`` adds a leading axis ([k, D]); the MLP policy
    wants one flat vector ([k * D]: 48 values for the sticks, 51 for the gripper). At
    reset the first observation fills all k slots, so the stack never holds zeros that
    no state produced.
    """

    def __init__(self, env: gym.Env, k: int) -> None:
        super().__init__(env)
        if not isinstance(k, int) or k < 1:
            raise ValueError(f"k must be an integer >= 1, got {k!r}")
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"StackStates needs a 1-D Box observation space, got {space}")
        self.k = k
        self.observation_space = gym.spaces.Box(
            np.tile(space.low, k), np.tile(space.high, k), (k * space.shape[0],), space.dtype
        )
        self._frames: deque[np.ndarray] = deque(maxlen=k)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        first = np.asarray(obs, dtype=self.observation_space.dtype)
        self._frames.clear()
        self._frames.extend([first] * self.k)
        return self._stacked(), info

    def observation(self, observation: np.ndarray) -> np.ndarray:
        self._frames.append(np.asarray(observation, dtype=self.observation_space.dtype))
        return self._stacked()

    def _stacked(self) -> np.ndarray:
        return np.concatenate(self._frames)


def debris_height(states: np.ndarray) -> np.ndarray:
    """Mean y of the three debris of each state ([..., D] -> [...]), float32."""
    states = np.asarray(states, dtype=np.float32)
    return states[..., list(DEBRIS_Y)].mean(axis=-1).astype(np.float32)


class DebrisHeightReward(gym.Wrapper):
    """Reward = mean y of the three debris in s_{t+1}, in about [-1.1, 1.0].

    Must wrap the raw state env (before ``StackStates``): it reads the state vector the
    env returns. ``info["eval_score"]`` (the task's success) is left as it is.
    """

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        return obs, float(debris_height(obs)), terminated, truncated, info
