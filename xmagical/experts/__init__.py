"""Scripted expert controllers, one per embodiment, that read the env's physical state."""

from xmagical.experts.base import Policy, RandomPolicy
from xmagical.experts.noise import DEFAULT_NOISE
from xmagical.experts.registry import POLICIES, make_policy

__all__ = ["DEFAULT_NOISE", "POLICIES", "Policy", "RandomPolicy", "make_policy"]
