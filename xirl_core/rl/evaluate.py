"""Evaluation: seeded episodes with deterministic actions on envs kept apart from training.

The score is XIRL's success metric (docs/design/rl.md): the mean over episodes of the
final ``info["eval_score"]`` (the fraction of debris in the goal when the episode
ends). The return is that of the env's own sparse reward, so it means the same for
every reward kind. Episodes run side by side, one env each, so the policy acts on all
of them in one forward pass.

Videos: ``record`` > 0 renders the first ``record`` episodes (the allocentric view at
``video_size`` px, at the reset and after every step, so T + 1 frames for T steps) and
hands each one to ``on_video`` when it ends. Rendering only reads the scene, so the
results are those of an evaluation without videos. The frames of the recorded
episodes are held in memory until each ends (``record x (T + 1) x video_size^2 x 3``
bytes at most: 2 x 51 x 128^2 x 3, about 5 MB, for the defaults on the long stick).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

from xirl_core.data.codec import write_video
from xirl_core.io import is_temp_name, temp_sibling

Policy = Callable[[np.ndarray], np.ndarray]  # observations [N, D] -> actions [N, A]
VideoSink = Callable[[int, np.ndarray], None]  # (episode j, frames [T + 1, R, R, 3] uint8)

VIDEO_VIEW = "allo"  # the whole arena, as the learned reward sees it


def evaluate(
    policy: Policy,
    envs: list[gym.Env],
    seeds: list[int],
    *,
    record: int = 0,
    video_size: int = 128,
    on_video: VideoSink | None = None,
) -> dict[str, float]:
    """Run episode j from ``reset(seed=seeds[j])`` until it ends, ``len(envs)`` at a time;
    return ``eval/success``, ``eval/return`` and ``eval/length`` (means over episodes).

    With ``record`` > 0 and ``on_video`` given, ``on_video(j, frames)`` is called when
    episode j < ``record`` ends, ``frames`` its uint8 RGB renders (T + 1, R, R, 3).
    """
    if record < 0:
        raise ValueError(f"record must be >= 0, got {record}")
    if on_video is None:
        record = 0
    scores: list[float] = []
    returns: list[float] = []
    lengths: list[int] = []
    for start in range(0, len(seeds), len(envs)):
        round_seeds = seeds[start : start + len(envs)]
        active = envs[: len(round_seeds)]
        obs = np.stack(
            [env.reset(seed=int(s))[0] for env, s in zip(active, round_seeds, strict=True)]
        )
        # Frames of the recorded episodes of this round, by env index.
        frames: dict[int, list[np.ndarray]] = {
            i: [_render(active[i], video_size)] for i in range(len(active)) if start + i < record
        }
        ret = np.zeros(len(active))
        length = np.zeros(len(active), dtype=np.int64)
        running = np.ones(len(active), dtype=bool)
        final = np.zeros(len(active))
        while running.any():
            idx = np.flatnonzero(running)
            actions = policy(obs[idx])
            for a, i in zip(actions, idx, strict=True):
                o, r, terminated, truncated, info = active[i].step(a)
                obs[i] = o
                ret[i] += r
                length[i] += 1
                if i in frames:
                    frames[i].append(_render(active[i], video_size))
                if terminated or truncated:
                    running[i] = False
                    final[i] = info["eval_score"]
                    if i in frames and on_video is not None:
                        on_video(start + i, np.stack(frames.pop(i)))
        scores += final.tolist()
        returns += ret.tolist()
        lengths += length.tolist()
    return {
        "eval/success": float(np.mean(scores)),
        "eval/return": float(np.mean(returns)),
        "eval/length": float(np.mean(lengths)),
    }


def _render(env: gym.Env, size: int) -> np.ndarray:
    return env.unwrapped.render_view(VIDEO_VIEW, resolution=size)


def video_name(step: int, episode: int) -> str:
    """``step_0005000_ep0.mp4``: evaluation at ``step`` env transitions, its episode j."""
    return f"step_{step:07d}_ep{episode}.mp4"


def write_eval_video(path: Path, frames: np.ndarray) -> Path:
    """Encode ``frames`` to ``path`` (mp4) so that ``path`` is never seen half written:
    a hidden temporary name in the same folder, keeping the extension, then
    ``os.replace`` (an existing video of that name is replaced)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_sibling(path, suffix=path.suffix)
    try:
        write_video(tmp, frames)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def remove_stale_videos(folder: Path) -> int:
    """Delete the temporary files a crash left in a videos folder; return how many."""
    folder = Path(folder)
    if not folder.is_dir():
        return 0
    stale = [p for p in folder.iterdir() if p.is_file() and is_temp_name(p.name)]
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)
