"""The RL envs: one SweepToTop state env with XIRL's wrappers, and N of them in lock-step.

``EnvBatch`` is a small vector env of our own rather than gymnasium's ``SyncVectorEnv``:
gymnasium 1.x resets a finished env inside ``step`` (or on the next one), so the last
state of an episode is gone, or paired with the wrong transition, by the time a learned
reward wants to render it. Here the three phases are explicit and the caller orders
them: ``step`` (every env moves to s_{t+1}), ``render`` (the renders of those s_{t+1}),
``reset_finished`` (only then do finished envs start their next episode).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import xmagical
from xirl_core.rl.rewards import RewardSource
from xirl_core.rl.wrappers import StackStates

REWARD_VIEW = "allo"  # the learned reward sees the whole arena, as the demos do


def make_rl_env(
    embodiment: str,
    variant: str = "TestLayout",
    frame_stack: int = 3,
    max_episode_steps: int | None = None,
    reward: RewardSource | None = None,
) -> gym.Env:
    """A state env: the benchmark's time limit (or ``max_episode_steps``), then the reward
    source's wrapper if any, then ``StackStates(frame_stack)``."""
    kwargs = {} if max_episode_steps is None else {"max_episode_steps": int(max_episode_steps)}
    env = xmagical.make_env(embodiment, "state", REWARD_VIEW, variant, **kwargs)
    if reward is not None:
        env = reward.wrap_env(env)
    return StackStates(env, frame_stack)


@dataclass
class VectorStep:
    """What ``EnvBatch.step`` returns: one row per env, none of them reset yet."""

    next_obs: np.ndarray  # [N, D] float32, observation of s_{t+1}
    rewards: np.ndarray  # [N] float32, as the (wrapped) envs returned them
    terminated: np.ndarray  # [N] bool, a real end of the task (never in SweepToTop)
    truncated: np.ndarray  # [N] bool, the time limit
    eval_scores: np.ndarray  # [N] float32, info["eval_score"] of s_{t+1}


class EnvBatch:
    """N envs stepped together. ``obs`` is the observation each env's policy sees next."""

    def __init__(self, envs: list[gym.Env]) -> None:
        if not envs:
            raise ValueError("EnvBatch needs at least one env")
        self.envs = list(envs)
        self.obs: np.ndarray | None = None

    @property
    def num_envs(self) -> int:
        return len(self.envs)

    def reset(self, seeds: list[int]) -> np.ndarray:
        """Reset env i with ``seeds[i]``; later resets continue each env's own generator."""
        if len(seeds) != self.num_envs:
            raise ValueError(f"expected {self.num_envs} seeds, got {len(seeds)}")
        self.obs = np.stack(
            [env.reset(seed=int(s))[0] for env, s in zip(self.envs, seeds, strict=True)]
        )
        return self.obs.copy()

    def step(self, actions: np.ndarray) -> VectorStep:
        """Step every env with its row of ``actions``; finished envs stay finished until
        ``reset_finished``."""
        if self.obs is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, dtype=np.float32)
        if actions.shape[0] != self.num_envs:
            raise ValueError(f"expected {self.num_envs} actions, got shape {actions.shape}")
        results = [env.step(a) for env, a in zip(self.envs, actions, strict=True)]
        step = VectorStep(
            next_obs=np.stack([r[0] for r in results]).astype(np.float32),
            rewards=np.array([r[1] for r in results], dtype=np.float32),
            terminated=np.array([r[2] for r in results], dtype=bool),
            truncated=np.array([r[3] for r in results], dtype=bool),
            eval_scores=np.array([r[4]["eval_score"] for r in results], dtype=np.float32),
        )
        self.obs = step.next_obs.copy()
        return step

    def render(self, size: int) -> np.ndarray:
        """uint8 [N, size, size, 3]: the allocentric render of every env's current state."""
        return np.stack(
            [env.unwrapped.render_view(REWARD_VIEW, resolution=size) for env in self.envs]
        )

    def reset_finished(self, done: np.ndarray) -> None:
        """Start a new episode in each env whose ``done`` is true; ``obs`` gets its reset."""
        if self.obs is None:
            raise RuntimeError("call reset() before reset_finished()")
        for i in np.flatnonzero(done):
            self.obs[i] = self.envs[i].reset()[0]

    def close(self) -> None:
        for env in self.envs:
            env.close()
