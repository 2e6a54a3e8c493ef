"""The policy interface shared by the scripted experts and the random baseline."""

from __future__ import annotations

import numpy as np

from xmagical.errors import XMagicalError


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


def make_policy(name: str, embodiment: str, noise: float = 0.1) -> Policy:
    """``name``: "scripted" (the embodiment's expert) or "random"."""
    if name not in POLICIES:
        raise XMagicalError(f"unknown policy {name!r}; allowed: {', '.join(POLICIES)}")
    return POLICIES[name](embodiment, noise)


def _random(embodiment: str, noise: float) -> Policy:
    return RandomPolicy()


def _scripted(embodiment: str, noise: float) -> Policy:
    from xmagical.experts.scripted import make_expert

    return make_expert(embodiment, noise)


POLICIES = {"scripted": _scripted, "random": _random}
