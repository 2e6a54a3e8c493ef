"""Unicycle steering shared by the experts.

The robots are non-holonomic: a0 sets forward speed (0.8 u/s at a0 >= 0.8) and a1
a turn rate of about 40 * a1 rad/s (at most 2.5), so an action that turns by ``err``
radians within one 0.125 s step is a1 = err / 5 (docs/xmagical.md, "Actions").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MAX_A1 = 2.5 / 40.0  # a1 beyond this no longer turns faster


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def heading_towards(x: float, y: float, tx: float, ty: float) -> float:
    """The body angle that faces (tx, ty): angle 0 faces +y, positive is counter-clockwise."""
    return math.atan2(-(tx - x), ty - y)


@dataclass(frozen=True)
class Steering:
    """PD gains on heading: sticks with a large moment (longstick) need more damping."""

    kp: float = 0.2
    kd: float = 0.0
    max_a1: float = MAX_A1

    def turn(self, err: float, omega: float) -> float:
        a1 = self.kp * err - self.kd * omega
        return max(-self.max_a1, min(self.max_a1, a1))


def drive_to(
    pose: tuple[float, float, float],
    omega: float,
    target: tuple[float, float],
    steering: Steering,
    speed: float = 1.0,
    reverse_ok: bool = False,
) -> tuple[float, float]:
    """(a0, a1) that heads for ``target``; slows down while the heading is off."""
    x, y, angle = pose
    want = heading_towards(x, y, *target)
    err = wrap(want - angle)
    sign = 1.0
    if reverse_ok and abs(err) > math.pi / 2:  # back up instead of turning round
        err = wrap(err + math.pi)
        sign = -1.0
    dist = math.hypot(target[0] - x, target[1] - y)
    a0 = sign * speed * max(0.0, math.cos(err)) ** 4 * min(1.0, dist / 0.1)
    return a0, steering.turn(err, omega)
