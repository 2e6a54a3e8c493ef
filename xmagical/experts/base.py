"""The policy interface shared by the scripted experts and the random baseline."""

from __future__ import annotations

import numpy as np


class Policy:
    """Maps the unwrapped env's current state to an action.

    ``reset`` is called after every ``env.reset`` with the generator that drives the
    policy's own randomness (noise, detours), so one seed fixes a whole episode.
    """

    def reset(self, env, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, env) -> np.ndarray:
        raise NotImplementedError


class RandomPolicy(Policy):
    """Uniform random actions: keeps failures, for diagnostics."""

    def act(self, env) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, env.action_dim).astype(np.float32)
