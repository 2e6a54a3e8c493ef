"""Policies by name: what ``xirl collect --policy`` chooses from."""

from __future__ import annotations

from collections.abc import Callable

from xmagical.errors import XMagicalError
from xmagical.experts.base import Policy, RandomPolicy
from xmagical.experts.noise import DEFAULT_NOISE
from xmagical.experts.scripted import make_expert

POLICIES: dict[str, Callable[[str, float], Policy]] = {
    "scripted": make_expert,
    "random": lambda embodiment, noise: RandomPolicy(),
}


def make_policy(name: str, embodiment: str, noise: float = DEFAULT_NOISE) -> Policy:
    """``name``: "scripted" (the embodiment's expert) or "random" (keeps failures)."""
    if name not in POLICIES:
        raise XMagicalError(f"unknown policy {name!r}; allowed: {', '.join(POLICIES)}")
    return POLICIES[name](embodiment, noise)
