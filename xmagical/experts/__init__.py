"""Scripted expert controllers, one per embodiment, that read the env's physical state."""

from xmagical.experts.base import POLICIES, Policy, RandomPolicy, make_policy

__all__ = ["POLICIES", "Policy", "RandomPolicy", "make_policy"]
