"""Scripted experts (work in progress: replaced by per-embodiment strategies)."""

from __future__ import annotations

import numpy as np

from xmagical.experts.base import Policy


class _Straight(Policy):
    def __init__(self, embodiment: str, noise: float) -> None:
        self.noise = noise

    def act(self, env) -> np.ndarray:
        a = np.zeros(env.action_dim, np.float32)
        a[0] = 1.0
        a[:2] += self.noise * self.rng.standard_normal(2)
        return np.clip(a, -1, 1).astype(np.float32)


def make_expert(embodiment: str, noise: float) -> Policy:
    return _Straight(embodiment, noise)
