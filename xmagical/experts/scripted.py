"""One scripted expert per embodiment, by name."""

from __future__ import annotations

from xmagical.errors import XMagicalError
from xmagical.experts.base import Policy
from xmagical.experts.control import Steering
from xmagical.experts.gripper import GripperExpert
from xmagical.experts.sticks import StickExpert

_STICKS = {
    "shortstick": (0.3, Steering(kp=0.2, kd=0.0), False),
    "mediumstick": (0.6, Steering(kp=0.2, kd=0.01), False),
    "longstick": (1.6, Steering(kp=0.15, kd=0.03), True),
}


def make_expert(embodiment: str, noise: float) -> Policy:
    """The embodiment's expert; ``noise`` in [0, 1] (0: deterministic)."""
    if embodiment in _STICKS:
        length, steering, sweep = _STICKS[embodiment]
        return StickExpert(length, noise, steering, sweep)
    if embodiment == "gripper":
        return GripperExpert(noise)
    allowed = ", ".join(["gripper", *_STICKS])
    raise XMagicalError(f"no expert for embodiment {embodiment!r}; allowed: {allowed}")
