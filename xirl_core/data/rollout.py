"""One episode of a policy in an X-MAGICAL env, recorded frame by frame.

A demo's frame t is the render after t steps (frame 0: the reset), so an episode of T
steps has T + 1 frames and T + 1 state vectors but T actions and T rewards.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import xmagical
from xmagical.experts import Policy
from xmagical.experts.step_back import StepBack

# ``info["eval_score"]`` is the fraction of debris in the goal; 1.0 means all three.
SOLVED_SCORE = 1.0


@dataclass
class Episode:
    """A recorded rollout; ``solved`` is True iff it stopped because the task was done."""

    frames: np.ndarray  # (T + 1, H, W, 3) uint8 RGB
    states: np.ndarray  # (T + 1, D) float32
    actions: np.ndarray  # (T, A) float32
    rewards: np.ndarray  # (T,) float32
    solved: bool

    @property
    def length(self) -> int:
        """T, the number of steps (frames are T + 1)."""
        return int(self.actions.shape[0])


def make_collect_env(
    embodiment: str, view: str, variant: str, max_steps: int, image_size: int
) -> gym.Env:
    """A state-observation env truncating at ``max_steps``; frames come from ``render_view``."""
    return xmagical.make_env(
        embodiment,
        "state",
        view,
        variant,
        max_episode_steps=max_steps,
        resolution=image_size,
    )


def run_episode(
    env: gym.Env,
    policy: Policy,
    *,
    env_seed: int,
    policy_rng: np.random.Generator,
    view: str,
    image_size: int,
    after_solved: int = 0,
) -> Episode:
    """Roll ``policy`` from ``env.reset(seed=env_seed)`` until solved or truncated.

    The episode stops at the first step whose ``eval_score`` is 1.0 (so a solved
    episode's last reward is 1.0), else when the env's time limit truncates it. With
    ``after_solved`` > 0 a solved episode goes on for a number of steps drawn uniformly
    from 0 .. ``after_solved`` (``policy_rng``), the robot stepping back (``StepBack``),
    and ends early, before the step, should a block leave the goal.
    """
    inner = env.unwrapped
    state, _ = env.reset(seed=env_seed)
    policy.reset(inner, policy_rng)
    frames = [inner.render_view(view, resolution=image_size)]
    states = [np.asarray(state, np.float32)]
    actions: list[np.ndarray] = []
    rewards: list[float] = []
    solved, tail = False, 0  # tail: the steps still to record once the task is done
    while True:
        action = np.asarray(policy.act(inner), dtype=np.float32).reshape(-1)
        state, reward, terminated, truncated, info = env.step(action)
        done = info["eval_score"] >= SOLVED_SCORE
        if solved and not done:
            break  # a block left the goal: the demo ends at the last finished frame
        actions.append(action)
        rewards.append(float(reward))
        states.append(np.asarray(state, np.float32))
        frames.append(inner.render_view(view, resolution=image_size))
        if terminated or truncated:
            break
        if solved:
            tail -= 1
        elif done:
            solved = True
            if after_solved > 0:
                tail = int(policy_rng.integers(0, after_solved + 1))
                policy = StepBack(int(env.action_space.shape[0]))
                policy.reset(inner, policy_rng)
        if solved and tail == 0:
            break
    return Episode(
        frames=np.stack(frames),
        states=np.stack(states),
        actions=np.stack(actions).astype(np.float32),
        rewards=np.asarray(rewards, np.float32),
        solved=solved,
    )
