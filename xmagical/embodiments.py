"""The four robots of X-MAGICAL and the control law they share.

Every robot is a dynamic body dragged by a kinematic *control body*: a pivot joint
with no position correction matches velocities (force cap 5), and a gear joint
turns the body (bias cap 2.5 rad/s, torque cap 1). Each physics substep the control
body is placed ``rel_turn`` radians ahead of the body and given the body's forward
direction times ``target_speed``; with the solver's one-substep lag this settles at
``40 * a1`` rad/s, as measured on the original (spec, "Embodiments").
"""

from __future__ import annotations

import math

import numpy as np
import pymunk as pm

from xmagical import palette
from xmagical.drawing import UNIT_CIRCLE, Polygon, inset_convex, to_world
from xmagical.physics import ROBOT_GROUP, Dynamics

ROBOT_MASS = 1.0
MAX_SPEED = 0.8  # u/s: |a0| above 0.8 saturates
MAX_REL_TURN = 1.5
TURN_MAX_BIAS = 2.5  # rad/s
ROBOT_FRICTION = 0.5
EYE_RADIUS, PUPIL_RADIUS, PUPIL_OFFSET = 0.04, 0.024, 0.014
# Pupils sit on light eye bodies tied by a damped rotary spring (k 0.1, c 0.003): far
# faster than the 8 Hz control, so their lag is the quasi-static c / k * omega.
PUPIL_LAG_PER_RAD_S = 0.003 / 0.1


class Embodiment:
    """A robot in a space. Subclasses set ``name``, ``action_dim`` and build shapes."""

    name: str = ""
    action_dim: int = 2
    eye_offsets: tuple[tuple[float, float], ...] = ((-0.06, 0.0), (0.06, 0.0))

    def __init__(
        self,
        space: pm.Space,
        dynamics: Dynamics,
        position: tuple[float, float] = (0.0, -0.6),
        angle: float = 0.0,
    ) -> None:
        self.space = space
        self.body = pm.Body(ROBOT_MASS, self._moment())
        self.body.position = position
        self.body.angle = angle
        self.filter = pm.ShapeFilter(group=ROBOT_GROUP)
        shapes = self._body_shapes(self.body)
        for shape in shapes:
            shape.friction = ROBOT_FRICTION
            shape.filter = self.filter
        self.control_body = pm.Body(body_type=pm.Body.KINEMATIC)
        self.control_body.position = position
        self.control_body.angle = angle
        pivot = pm.PivotJoint(self.control_body, self.body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = dynamics.robot_pos_force
        gear = pm.GearJoint(self.control_body, self.body, 0.0, 1.0)
        gear.error_bias = 0.0
        gear.max_bias = TURN_MAX_BIAS
        gear.max_force = dynamics.robot_rot_force
        space.add(self.body, *shapes, self.control_body, pivot, gear)
        self.target_speed = 0.0
        self.rel_turn = 0.0

    # -- hooks -------------------------------------------------------------------------
    def _moment(self) -> float:
        raise NotImplementedError

    def _body_shapes(self, body: pm.Body) -> list[pm.Shape]:
        raise NotImplementedError

    def _body_polygons(self) -> list[Polygon]:
        raise NotImplementedError

    # -- control -----------------------------------------------------------------------
    def set_action(self, action: np.ndarray) -> None:
        """``action`` is already validated and clipped to [-1, 1]."""
        self.target_speed = min(max(float(action[0]), -MAX_SPEED), MAX_SPEED)
        self.rel_turn = min(max(float(action[1]), -MAX_REL_TURN), MAX_REL_TURN)

    def update(self) -> None:
        """Runs before every physics substep."""
        angle = self.body.angle
        speed = self.target_speed
        self.control_body.velocity = (-speed * math.sin(angle), speed * math.cos(angle))
        self.control_body.angle = angle + self.rel_turn

    def extra_state(self) -> list[float]:
        """Embodiment-specific entries appended to the state vector."""
        return []

    # -- drawing -----------------------------------------------------------------------
    def polygons(self) -> list[Polygon]:
        return self._body_polygons() + self._eye_polygons()

    def _eye_polygons(self) -> list[Polygon]:
        look = self.body.angle - PUPIL_LAG_PER_RAD_S * self.body.angular_velocity
        dx, dy = -PUPIL_OFFSET * math.sin(look), PUPIL_OFFSET * math.cos(look)
        out = []
        for ex, ey in self.eye_offsets:
            cx, cy = self.body.local_to_world((ex, ey))
            out.append(
                Polygon(to_world(EYE_RADIUS * UNIT_CIRCLE, cx, cy, 0.0), palette.EYE_WHITE, None)
            )
            out.append(
                Polygon(
                    to_world(PUPIL_RADIUS * UNIT_CIRCLE, cx + dx, cy + dy, 0.0), palette.PUPIL, None
                )
            )
        return out


class StickRobot(Embodiment):
    """A box perpendicular to its heading, like a plough blade: it pushes what it meets."""

    length: float = 0.0
    THICKNESS = 0.1

    def _moment(self) -> float:
        return pm.moment_for_box(ROBOT_MASS, (self.length, self.THICKNESS))

    def _local_box(self) -> np.ndarray:
        hx, hy = self.length / 2, self.THICKNESS / 2
        return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])

    def _body_shapes(self, body: pm.Body) -> list[pm.Shape]:
        return [pm.Poly(body, self._local_box().tolist())]

    def _body_polygons(self) -> list[Polygon]:
        x, y = self.body.position
        verts = to_world(self._local_box(), x, y, self.body.angle)
        return [Polygon(verts, palette.ROBOT_FILL, palette.ROBOT_OUTLINE)]


class Shortstick(StickRobot):
    name = "shortstick"
    length = 0.3


class Mediumstick(StickRobot):
    name = "mediumstick"
    length = 0.6


class Longstick(StickRobot):
    name = "longstick"
    length = 1.6


FINGER_MASS = 0.125
FINGER_FRICTION = 5.0
FINGER_PIVOT_X, FINGER_PIVOT_Y = 0.09, 0.02
FINGER_OPEN = math.pi / 8
FINGER_GAIN, FINGER_MAX_RATE = 10.0, 1.0
FINGER_INSET = 0.01
_UPPER_ARM = np.array([[-0.025, 0.0], [0.025, 0.0], [0.025, 0.22], [-0.025, 0.22]])
_LEFT_FOREARM = np.array([[0.0748, 0.3302], [0.0286, 0.3493], [-0.025, 0.22], [0.0212, 0.2009]])
_MIRROR = np.array([-1.0, 1.0])


def _poly_area(v: np.ndarray) -> float:
    return 0.5 * abs(float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])))


class Gripper(Embodiment):
    """A disc with two fingers that close on a block (a2 >= 0.393: fully closed)."""

    name = "gripper"
    action_dim = 3
    RADIUS = 0.2
    eye_offsets = ((-0.08, 0.06), (0.08, 0.06))

    def __init__(self, space: pm.Space, dynamics: Dynamics, position=(0.0, -0.6), angle=0.0):
        super().__init__(space, dynamics, position, angle)
        self.fingers: list[pm.Body] = []
        self.motors: list[pm.SimpleMotor] = []
        self.finger_parts: list[list[np.ndarray]] = []
        self.finger_insets: list[list[np.ndarray]] = []
        self.grip_target = FINGER_OPEN
        for side in (-1.0, 1.0):  # left finger first; side = -1 on the left
            parts = (
                [_UPPER_ARM, _LEFT_FOREARM]
                if side < 0
                else [_UPPER_ARM * _MIRROR, _LEFT_FOREARM * _MIRROR]
            )
            areas = [_poly_area(p) for p in parts]
            moment = sum(
                pm.moment_for_poly(FINGER_MASS * a / sum(areas), p.tolist())
                for p, a in zip(parts, areas, strict=True)
            )
            finger = pm.Body(FINGER_MASS, moment)
            pivot_world = self.body.local_to_world((side * FINGER_PIVOT_X, FINGER_PIVOT_Y))
            finger.position = pivot_world
            finger.angle = angle - side * FINGER_OPEN
            shapes = [pm.Poly(finger, p.tolist()) for p in parts]
            for shape in shapes:
                shape.friction = FINGER_FRICTION
                shape.filter = self.filter
            pivot = pm.PivotJoint(self.body, finger, pivot_world)
            pivot.error_bias = 0.0
            lo, hi = (0.0, FINGER_OPEN) if side < 0 else (-FINGER_OPEN, 0.0)
            limit = pm.RotaryLimitJoint(self.body, finger, lo, hi)
            motor = pm.SimpleMotor(self.body, finger, 0.0)
            motor.max_force = dynamics.finger_force
            space.add(finger, *shapes, pivot, limit, motor)
            self.fingers.append(finger)
            self.motors.append(motor)
            self.finger_parts.append(parts)
            self.finger_insets.append([inset_convex(p, FINGER_INSET) for p in parts])

    def _moment(self) -> float:
        return pm.moment_for_circle(ROBOT_MASS, 0.0, self.RADIUS)

    def _body_shapes(self, body: pm.Body) -> list[pm.Shape]:
        return [pm.Circle(body, self.RADIUS)]

    def set_action(self, action: np.ndarray) -> None:
        super().set_action(action)
        self.grip_target = min(max(FINGER_OPEN - float(action[2]), 0.0), FINGER_OPEN)

    def update(self) -> None:
        super().update()
        angle = self.body.angle
        for side, finger, motor in zip((-1.0, 1.0), self.fingers, self.motors, strict=True):
            rel = finger.angle - angle
            rate = FINGER_GAIN * (rel + side * self.grip_target)
            motor.rate = min(max(rate, -FINGER_MAX_RATE), FINGER_MAX_RATE)

    def finger_width(self) -> float:
        """1 when open, 0 when closed: the angle between the fingers over 45 degrees."""
        gap = self.fingers[0].angle - self.fingers[1].angle
        return min(max(math.degrees(gap) / 45.0, 0.0), 1.0)

    def extra_state(self) -> list[float]:
        return [self.finger_width()]

    def _body_polygons(self) -> list[Polygon]:
        out: list[Polygon] = []
        inner: list[Polygon] = []
        for finger, parts, insets in zip(
            self.fingers, self.finger_parts, self.finger_insets, strict=True
        ):
            fx, fy = finger.position
            for part, inset in zip(parts, insets, strict=True):
                out.append(
                    Polygon(
                        to_world(part, fx, fy, finger.angle),
                        palette.ROBOT_FILL,
                        palette.ROBOT_OUTLINE,
                    )
                )
                inner.append(
                    Polygon(to_world(inset, fx, fy, finger.angle), palette.FINGER_INNER, None)
                )
        x, y = self.body.position
        disc = to_world(self.RADIUS * UNIT_CIRCLE, x, y, 0.0)
        return out + inner + [Polygon(disc, palette.ROBOT_FILL, palette.ROBOT_OUTLINE)]


EMBODIMENTS: dict[str, type[Embodiment]] = {
    cls.name: cls for cls in (Gripper, Shortstick, Mediumstick, Longstick)
}
