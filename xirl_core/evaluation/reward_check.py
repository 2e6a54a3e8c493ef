"""Does a learned reward track task progress? Rank correlations on demos and rollouts.

Two kinds of frames are scored: held-out demos read from a dataset (progress = the
fraction of debris in the goal, from the demo's saved env rewards), and partial or
failed rollouts of a noisy expert, whose frames are pooled so that the reward must
rank unfinished states of many episodes consistently, as RL will ask of it. Each
frame is also given a hand-made dense signal, the mean debris height, which rises
smoothly where progress moves in thirds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

import xmagical
from xirl_core.data.dataset import VideoRecord
from xmagical.experts import make_policy

DEBRIS_Y = slice(3, 8, 2)  # state indices of the three debris y coordinates


@dataclass(frozen=True)
class ScoredFrames:
    """Frames with, per frame, the env's progress and the mean debris height."""

    frames: np.ndarray  # uint8 [N, H, W, 3]
    progress: np.ndarray  # [N] fraction of debris in the goal
    height: np.ndarray  # [N] mean debris y


def demo_frames(record: VideoRecord) -> ScoredFrames:
    """A demo's frames; frame t's progress is the env reward after step t (0 at reset)."""
    states, rewards = record.load_states(), record.load_rewards()
    if states is None or rewards is None:
        raise ValueError(f"{record.path}: needs states.npy and rewards.npy")
    frames = record.load_frames()
    progress = np.concatenate([[0.0], rewards]).astype(np.float32)
    return ScoredFrames(frames, progress, states[:, DEBRIS_Y].mean(axis=1))


def noisy_rollouts(
    embodiment: str,
    episodes: int,
    image_size: int,
    noise: float = 0.3,
    seed: int = 0,
) -> list[ScoredFrames]:
    """Episodes of the noisy expert at the env's own horizon, each cut at a random step.

    The cut keeps rollouts partial (most end before the task is solved), and the high
    noise makes some fail outright: the states an RL agent visits early on.
    """
    env = xmagical.make_env(embodiment)
    u = env.unwrapped
    policy = make_policy("scripted", embodiment, noise)
    rng = np.random.default_rng(seed)
    horizon = env.spec.max_episode_steps
    out = []
    for _ in range(episodes):
        env.reset(seed=int(rng.integers(2**31)))
        policy.reset(u, np.random.default_rng(int(rng.integers(2**31))))
        cut = int(rng.integers(horizon // 4, horizon + 1))
        frames = [u.render_view("allo", resolution=image_size)]
        progress, height = [u.eval_score()], [u.state_vector()[DEBRIS_Y].mean()]
        for _ in range(cut):
            _, _, _, truncated, info = env.step(policy.act(u))
            frames.append(u.render_view("allo", resolution=image_size))
            progress.append(info["eval_score"])
            height.append(u.state_vector()[DEBRIS_Y].mean())
            if truncated:
                break
        out.append(
            ScoredFrames(
                np.stack(frames),
                np.asarray(progress, np.float32),
                np.asarray(height, np.float32),
            )
        )
    env.close()
    return out


def correlations(
    reward: Callable[[np.ndarray], np.ndarray], items: list[ScoredFrames], batch: int = 256
) -> dict[str, float]:
    """Spearman's rho of the reward against progress and against debris height.

    ``pooled``: all frames of all items together; ``per_video``: the mean over items
    of the within-item correlation (items whose progress never changes are skipped
    for the progress figure, as rho is undefined there).
    """
    rewards = []
    for item in items:
        rs = [reward(item.frames[i : i + batch]) for i in range(0, len(item.frames), batch)]
        rewards.append(np.concatenate(rs))
    r_all = np.concatenate(rewards)
    p_all = np.concatenate([i.progress for i in items])
    h_all = np.concatenate([i.height for i in items])
    per_p = [_rho(r, i.progress) for r, i in zip(rewards, items, strict=True)]
    per_h = [_rho(r, i.height) for r, i in zip(rewards, items, strict=True)]
    return {
        "frames": int(len(r_all)),
        "videos": len(items),
        "pooled/progress": _rho(r_all, p_all),
        "pooled/height": _rho(r_all, h_all),
        "per_video/progress": _nanmean(per_p),
        "per_video/height": _nanmean(per_h),
    }


def _rho(a: np.ndarray, b: np.ndarray) -> float:
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(stats.spearmanr(a, b).statistic)


def _nanmean(values: list[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")
