"""Evaluation: seeded episodes with deterministic actions on envs kept apart from training.

The score is XIRL's success metric (spec xirl.md, "SAC"): the mean over episodes of the
final ``info["eval_score"]`` (the fraction of debris in the goal when the episode
ends). The return is that of the env's own sparse reward, so it means the same for
every reward kind. Episodes run side by side, one env each, so the policy acts on all
of them in one forward pass.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

Policy = Callable[[np.ndarray], np.ndarray]  # observations [N, D] -> actions [N, A]


def evaluate(policy: Policy, envs: list[gym.Env], seeds: list[int]) -> dict[str, float]:
    """Run episode j from ``reset(seed=seeds[j])`` until it ends, ``len(envs)`` at a time;
    return ``eval/success``, ``eval/return`` and ``eval/length`` (means over episodes)."""
    scores: list[float] = []
    returns: list[float] = []
    lengths: list[int] = []
    for start in range(0, len(seeds), len(envs)):
        round_seeds = seeds[start : start + len(envs)]
        active = envs[: len(round_seeds)]
        obs = np.stack(
            [env.reset(seed=int(s))[0] for env, s in zip(active, round_seeds, strict=True)]
        )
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
                if terminated or truncated:
                    running[i] = False
                    final[i] = info["eval_score"]
        scores += final.tolist()
        returns += ret.tolist()
        lengths += length.tolist()
    return {
        "eval/success": float(np.mean(scores)),
        "eval/return": float(np.mean(returns)),
        "eval/length": float(np.mean(lengths)),
    }
