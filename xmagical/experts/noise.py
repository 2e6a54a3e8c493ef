"""Controlled perturbations of an expert, so demos of one body are not all alike.

Experts plan "intent" actions (a0 = 1: full speed). ``noise`` = 0 makes an expert
deterministic and passes them through. Above 0:

- each episode draws a temperament ``speed`` = 1 - 6 * noise * u^3 (u uniform in
  [0, 1], at least 0.3) that scales the forward speed (of the 0.8 u/s top speed, where
  a0 saturates) and the turn rate, as demonstrators differ in pace: most go near full
  pace, a few as slow as 1 - 6 * noise (a uniform pace made the average demo half
  again as long as a full-pace one);
- each action gets Gaussian noise (std 0.5 * noise on a0, 0.05 * noise on the turn,
  whose useful range is only +-0.0625);
- before a manoeuvre the expert sometimes (probability 2 * noise) takes a detour
  through a random point of a region it chooses (one its body can reach without
  hitting walls), and it draws habits (such as how far from a block it lines up);
- when several targets remain it sometimes (probability 3 * noise) takes a random one
  instead of the nearest.
"""

from __future__ import annotations

import numpy as np

from xmagical.errors import XMagicalError

DEFAULT_NOISE = 0.1  # on by default, small: demos differ, and >= 95% still succeed
TOP_SPEED_A0 = 0.8  # a0 saturates here: target speed = clip(a0, +-0.8) (docs/xmagical.md)


class ExpertNoise:
    def __init__(self, level: float) -> None:
        if not 0.0 <= level <= 1.0:
            raise XMagicalError(f"expert noise must be in [0, 1], got {level}")
        self.level = level
        self.detour: tuple[float, float] | None = None
        self.speed = 1.0

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.detour = None
        self.speed = 1.0
        if self.level > 0:
            slowdown = 6.0 * self.level * float(rng.uniform()) ** 3
            self.speed = max(0.3, 1.0 - slowdown)

    def maybe_detour(self, xs: tuple[float, float], ys: tuple[float, float]) -> None:
        """With probability 2 * noise, sets ``detour`` to a point of the box xs x ys."""
        if self.level > 0 and self.rng.random() < 2.0 * self.level:
            self.detour = (float(self.rng.uniform(*xs)), float(self.rng.uniform(*ys)))

    def habit(self, spread: float) -> float:
        """A per-episode offset in [0, spread * 10 * noise] (0 without noise)."""
        return float(self.rng.uniform(0.0, spread * min(1.0, 10.0 * self.level)))

    def wander(self) -> bool:
        """True with probability 3 * noise: the expert picks its next target at random."""
        return self.level > 0 and self.rng.random() < 3.0 * self.level

    def perturb(self, action: np.ndarray) -> np.ndarray:
        if self.level > 0:
            action = action.astype(np.float64)
            action[0] *= TOP_SPEED_A0 * self.speed
            action[1] *= self.speed
            scale = np.full(action.shape, 0.5 * self.level)
            scale[1] = 0.05 * self.level
            action = action + scale * self.rng.standard_normal(action.shape)
        return np.clip(action, -1.0, 1.0).astype(np.float32)
