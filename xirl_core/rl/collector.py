"""One training step of N envs, turned into N transitions with their rewards.

The order inside a step is what makes learned rewards right (docs/design/rl.md, "Learned
rewards"): step all envs to s_{t+1}; render every s_{t+1} (before any reset, so an
episode's last transition is paired with its own last frame, not the next episode's
first); compute all N rewards in one call of the reward source; only then reset the
finished envs. Every env step yields exactly one transition, in env order, none dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xirl_core.rl.envs import EnvBatch
from xirl_core.rl.rewards import RewardSource


@dataclass
class Transitions:
    """N transitions, row i from env i; ``obs``/``next_obs`` are s_t / s_{t+1}."""

    obs: np.ndarray  # [N, D] float32
    actions: np.ndarray  # [N, A] float32
    rewards: np.ndarray  # [N] float32, the training reward
    next_obs: np.ndarray  # [N, D] float32
    terminated: np.ndarray  # [N] bool: stops bootstrapping
    truncated: np.ndarray  # [N] bool: the time limit; bootstraps


@dataclass(frozen=True)
class EpisodeEnd:
    """A finished training episode: its return (training reward), length, final score."""

    env_index: int
    episode_return: float
    length: int
    score: float


class Collector:
    """Steps an ``EnvBatch`` and rewards its transitions with a ``RewardSource``."""

    def __init__(self, envs: EnvBatch, reward: RewardSource) -> None:
        self.envs = envs
        self.reward = reward
        self._returns = np.zeros(envs.num_envs, dtype=np.float64)
        self._lengths = np.zeros(envs.num_envs, dtype=np.int64)

    def reset(self, seeds: list[int]) -> np.ndarray:
        """Start every env's first episode (seeded) and forget running returns."""
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return self.envs.reset(seeds)

    @property
    def obs(self) -> np.ndarray:
        if self.envs.obs is None:
            raise RuntimeError("call reset() first")
        return self.envs.obs

    def step(self, actions: np.ndarray) -> tuple[Transitions, list[EpisodeEnd]]:
        """Act in every env; return the N transitions and the episodes that ended."""
        obs = self.obs.copy()
        step = self.envs.step(actions)
        size = self.reward.render_size
        frames = None if size is None else self.envs.render(size)
        rewards = np.asarray(self.reward(step.rewards, frames), dtype=np.float32)
        if rewards.shape != (self.envs.num_envs,):
            raise ValueError(f"reward source returned shape {rewards.shape}")
        done = step.terminated | step.truncated
        self._returns += rewards
        self._lengths += 1
        ended = [
            EpisodeEnd(
                int(i), float(self._returns[i]), int(self._lengths[i]), float(step.eval_scores[i])
            )
            for i in np.flatnonzero(done)
        ]
        self._returns[done] = 0.0
        self._lengths[done] = 0
        self.envs.reset_finished(done)
        transitions = Transitions(
            obs=obs,
            actions=np.asarray(actions, dtype=np.float32).copy(),
            rewards=rewards,
            next_obs=step.next_obs,
            terminated=step.terminated,
            truncated=step.truncated,
        )
        return transitions, ended
