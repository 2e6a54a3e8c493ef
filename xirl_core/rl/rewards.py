"""Reward kinds of RL training: a registry of reward sources, each batched over envs.

A ``RewardSource`` turns one step of all training envs into their rewards. It may wrap
each env (a reward computed from the env's own state, like ``debris_height``), and it
may ask for the allocentric render of every env's next state s_{t+1} at
``render_size``, which the collector draws before any reset and passes in one array:
a learned reward then costs one reward-model call per step of all envs.

``REWARDS`` maps a kind's name (``RLConfig.reward``) to a builder; adding a kind is a
class and one line.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from xirl_core.config.rl import REWARD_KIND_NAMES
from xirl_core.errors import XirlError
from xirl_core.registry import Registry
from xirl_core.rl.wrappers import DebrisHeightReward


@runtime_checkable
class FrameReward(Protocol):
    """What the learned kinds need of a reward model (``xirl_core.reward.load_reward``)."""

    render_size: int

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        """uint8 frames [N, H, W, 3] -> float32 rewards [N]."""
        ...


class RewardSource:
    """The reward of one training step of N envs. Subclasses fill ``__call__``."""

    #: Side of the s_{t+1} renders ``__call__`` needs; None = no frames are rendered.
    render_size: int | None = None

    def wrap_env(self, env: gym.Env) -> gym.Env:
        """Wrap one raw state env (before frame stacking); default: unchanged."""
        return env

    def __call__(self, step_rewards: np.ndarray, frames: np.ndarray | None) -> np.ndarray:
        """float32 [N] rewards from the wrapped envs' rewards [N] and the renders
        [N, H, W, 3] of their next states (None when ``render_size`` is None)."""
        raise NotImplementedError


class EnvReward(RewardSource):
    """The task's sparse reward: the fraction of debris in the goal after the step."""

    def __call__(self, step_rewards: np.ndarray, frames: np.ndarray | None) -> np.ndarray:
        return np.asarray(step_rewards, dtype=np.float32)


class DebrisHeight(RewardSource):
    """Hand-made dense reward: mean debris y of s_{t+1} (``DebrisHeightReward``)."""

    def wrap_env(self, env: gym.Env) -> gym.Env:
        return DebrisHeightReward(env)

    def __call__(self, step_rewards: np.ndarray, frames: np.ndarray | None) -> np.ndarray:
        return np.asarray(step_rewards, dtype=np.float32)


def square_size(size: object) -> int:
    """A reward model's ``render_size`` as one side: an int, or a square (n, n) pair
    (the env renders square frames only)."""
    if isinstance(size, list | tuple) and len(size) == 2 and size[0] == size[1]:
        size = size[0]
    if isinstance(size, int | np.integer) and not isinstance(size, bool) and size >= 16:
        return int(size)
    raise XirlError(
        "a learned reward needs the reward model's render_size: an integer >= 16 or a "
        f"square (n, n) with n >= 16, got {size!r}"
    )


class LearnedReward(RewardSource):
    """A reward model applied to the renders of s_{t+1}, plus ``env_weight`` times the
    sparse env reward (0: the learned reward alone, as in the reference)."""

    def __init__(self, model: FrameReward, env_weight: float = 0.0) -> None:
        if not callable(model):
            raise XirlError(f"a reward model must be callable, got {type(model).__name__}")
        self.model = model
        self.render_size = square_size(getattr(model, "render_size", None))
        self.env_weight = float(env_weight)

    def __call__(self, step_rewards: np.ndarray, frames: np.ndarray | None) -> np.ndarray:
        if frames is None:
            raise XirlError("LearnedReward needs the renders of the next states")
        n = len(step_rewards)
        learned = np.asarray(self.model(frames), dtype=np.float32)
        if learned.shape != (n,):
            raise XirlError(
                f"reward model returned shape {learned.shape} for {n} frames; expected ({n},)"
            )
        if not np.all(np.isfinite(learned)):
            raise XirlError(f"reward model returned non-finite rewards: {learned.tolist()}")
        if self.env_weight:
            learned = learned + np.float32(self.env_weight) * np.asarray(step_rewards, np.float32)
        return learned


def _env(model: FrameReward | None, env_weight: float) -> RewardSource:
    return EnvReward()


def _debris_height(model: FrameReward | None, env_weight: float) -> RewardSource:
    return DebrisHeight()


def _needs_model(kind: str, model: FrameReward | None) -> FrameReward:
    if model is None:
        raise XirlError(
            f"reward kind {kind!r} needs a reward model: pass reward_model= or set reward_run"
        )
    return model


def _learned(model: FrameReward | None, env_weight: float) -> RewardSource:
    return LearnedReward(_needs_model("learned", model), env_weight=0.0)


def _learned_plus_env(model: FrameReward | None, env_weight: float) -> RewardSource:
    return LearnedReward(_needs_model("learned+env", model), env_weight=env_weight)


RewardBuilder = Callable[[FrameReward | None, float], RewardSource]

# One builder per name of the config's REWARD_KIND_NAMES.
REWARDS: Registry[RewardBuilder] = REWARD_KIND_NAMES.implemented_by(
    {
        "env": _env,
        "learned": _learned,
        "learned+env": _learned_plus_env,
        "debris_height": _debris_height,
    }
)

#: The kinds that need a reward model.
LEARNED_KINDS: frozenset[str] = frozenset({"learned", "learned+env"})


def make_reward_source(
    kind: str, model: FrameReward | None = None, env_weight: float = 1.0
) -> RewardSource:
    """The reward source of ``kind`` (a ``REWARDS`` name); ``model`` for the learned kinds,
    ``env_weight`` the weight of the env reward in ``learned+env``."""
    return REWARDS.get(kind)(model, env_weight)
