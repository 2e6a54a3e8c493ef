"""The four robots of X-MAGICAL and the control law they share.

Every robot is a dynamic body dragged by a kinematic *control body*: a pivot joint
with no position correction matches velocities (force cap 5), and a gear joint
turns the body (bias cap 2.5 rad/s, torque cap 1). Each physics substep the control
body is placed ``rel_turn`` radians ahead of the body and given the body's forward
direction times ``target_speed``; with the solver's one-substep lag this settles at
``40 * a1`` rad/s, as measured on the original.

Every robot also carries two "googly eyes": light dynamic bodies tied to the robot by
damped rotary springs. They are physics, not decoration: the springs push torque back
into the robot's rotation, which matters for the small sticks (docs/xmagical.md,
"Fidelity"). What is added to the space, and in which order, follows the original,
since the constraints' order is the solver's.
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
ROBOT_RADIUS = 0.2  # the size parameter every robot is built from
EYE_MASS = 0.1
EYE_MOMENT = pm.moment_for_circle(EYE_MASS, 0.0, ROBOT_RADIUS)  # 0.002, as the original
# The eye springs: natural frequency sqrt(k / I) = 7.1 rad/s (1.1 Hz), damping ratio 0.11,
# so the eyes wobble behind every turn for seconds, slower than the 8 Hz control.
EYE_STIFFNESS, EYE_DAMPING = 0.1, 0.003
# The original sets the springs' max_force to 0.001, but Chipmunk 7.0.2 (its pymunk 5.6)
# ignores max_force on damped springs; pymunk 7 enforces it, so inf gives the original's
# motion here.
EYE_SPRING_MAX_FORCE = math.inf
EYE_SPRING_MAX_BIAS = 3.0  # the original's; springs apply no bias, so it has no effect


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
        space.add(self.body, *shapes)
        # The original's order: robot, its parts, eyes, control body; then the eye
        # springs, the parts' joints, and the control joints last.
        part_constraints = self._add_parts(space, dynamics, angle)
        self.eyes = [pm.Body(EYE_MASS, EYE_MOMENT) for _ in self.eye_offsets]
        springs = []
        for eye in self.eyes:
            spring = pm.DampedRotarySpring(self.body, eye, 0.0, EYE_STIFFNESS, EYE_DAMPING)
            spring.max_force = EYE_SPRING_MAX_FORCE
            spring.max_bias = EYE_SPRING_MAX_BIAS
            springs.append(spring)
        self.control_body = pm.Body(body_type=pm.Body.KINEMATIC)
        self.control_body.position = position
        self.control_body.angle = angle
        space.add(*self.eyes, self.control_body)
        pivot = pm.PivotJoint(self.control_body, self.body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = dynamics.robot_pos_force
        gear = pm.GearJoint(self.control_body, self.body, 0.0, 1.0)
        gear.error_bias = 0.0
        gear.max_bias = TURN_MAX_BIAS
        gear.max_force = dynamics.robot_rot_force
        space.add(*springs, *part_constraints, pivot, gear)
        self.target_speed = 0.0
        self.rel_turn = 0.0

    # -- hooks -------------------------------------------------------------------------
    def _moment(self) -> float:
        raise NotImplementedError

    def _body_shapes(self, body: pm.Body) -> list[pm.Shape]:
        raise NotImplementedError

    def _body_polygons(self) -> list[Polygon]:
        raise NotImplementedError

    def _add_parts(self, space: pm.Space, dynamics: Dynamics, angle: float) -> list[pm.Constraint]:
        """Adds moving parts' bodies and shapes; returns their constraints, which the
        caller adds after the eye springs."""
        return []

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

    def moving_parts(self) -> list[pm.Body]:
        """The bodies that move rigidly with the robot when it is placed by hand."""
        return [self.body, self.control_body]

    def place(self, x: float, y: float, angle: float) -> None:
        """Moves the robot, at rest, rigidly to this pose (for scenes placed by hand)."""
        turn = angle - self.body.angle
        c, s = math.cos(turn), math.sin(turn)
        x0, y0 = self.body.position
        for body in self.moving_parts():
            dx, dy = body.position.x - x0, body.position.y - y0
            body.position = (x + c * dx - s * dy, y + s * dx + c * dy)
            body.angle += turn
            body.velocity, body.angular_velocity = (0.0, 0.0), 0.0
        for eye in self.eyes:  # shapeless: only their angle (the pupils) follows
            eye.angle += turn
            eye.angular_velocity = 0.0

    # -- drawing -----------------------------------------------------------------------
    def polygons(self) -> list[Polygon]:
        return self._body_polygons() + self._eye_polygons()

    def _eye_polygons(self) -> list[Polygon]:
        """White discs fixed on the body; each pupil looks along its eye body's angle."""
        out = []
        for (ex, ey), eye in zip(self.eye_offsets, self.eyes, strict=True):
            cx, cy = self.body.local_to_world((ex, ey))
            dx, dy = -PUPIL_OFFSET * math.sin(eye.angle), PUPIL_OFFSET * math.cos(eye.angle)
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
GRIPPER_RADIUS = ROBOT_RADIUS
# Finger geometry, from the radius as the original computes it: the pivots at
# (+-0.45 r, 0.1 r), an upper arm 0.25 r thick and 1.1 r long, a forearm 0.7 r long
# tilted inwards by 22.5 degrees at the upper arm's tip.
FINGER_PIVOT_X, FINGER_PIVOT_Y = 0.45 * GRIPPER_RADIUS, 0.1 * GRIPPER_RADIUS
FINGER_THICKNESS = 0.25 * GRIPPER_RADIUS
UPPER_ARM_LENGTH, FOREARM_LENGTH = 1.1 * GRIPPER_RADIUS, 0.7 * GRIPPER_RADIUS
FOREARM_TILT = math.pi / 8
FINGER_OPEN = math.pi / 8
FINGER_GAIN, FINGER_MAX_RATE = 10.0, 1.0
FINGER_DEAD_BAND = 1e-4  # motor rates smaller than this are set to 0, as the original
FINGER_INSET = 0.01
_MIRROR = np.array([-1.0, 1.0])


def _left_finger_parts() -> tuple[np.ndarray, np.ndarray]:
    """The left finger's upper arm and forearm, in the finger's frame (pivot at 0).

    The forearm is built as the original builds it, a centred box turned about its
    centre and then moved to the upper arm's tip, so its vertices carry the same bits.
    """
    t, length = FINGER_THICKNESS, FOREARM_LENGTH
    upper = np.array(
        [[-t / 2, 0.0], [t / 2, 0.0], [t / 2, UPPER_ARM_LENGTH], [-t / 2, UPPER_ARM_LENGTH]]
    )
    c, s = math.cos(-FOREARM_TILT), math.sin(-FOREARM_TILT)
    cx = -t / 2 + (t / 2) * c - (length / 2) * s
    cy = UPPER_ARM_LENGTH + (t / 2) * s + (length / 2) * c
    box = ((-t / 2, -length / 2), (t / 2, -length / 2), (t / 2, length / 2), (-t / 2, length / 2))
    forearm = np.array([(x * c - y * s + cx, x * s + y * c + cy) for x, y in box])
    return upper, forearm


def _finger_moment(upper: np.ndarray, forearm: np.ndarray) -> float:
    """The original's finger moment: both parts' eight vertices taken as ONE polygon (a
    non-simple one), so the figure depends on where each part's vertex list starts."""
    return pm.moment_for_poly(FINGER_MASS, np.concatenate([upper, forearm]).tolist())


def _finger_moments() -> tuple[float, float]:
    """(left, right) as the original orders the vertices: on the left each part's list
    starts at its corner 2, on the right (the mirror image) at its corner 0. This gives
    its 0.0050065 (left) and 0.0049830 (right)."""
    upper, forearm = _left_finger_parts()
    left = _finger_moment(np.roll(upper, -2, axis=0), np.roll(forearm, -2, axis=0))
    right = _finger_moment(upper * _MIRROR, forearm * _MIRROR)
    return left, right


class Gripper(Embodiment):
    """A disc with two fingers that close on a block (a2 >= 0.393: fully closed)."""

    name = "gripper"
    action_dim = 3
    RADIUS = GRIPPER_RADIUS
    eye_offsets = ((-0.08, 0.06), (0.08, 0.06))

    def __init__(self, space: pm.Space, dynamics: Dynamics, position=(0.0, -0.6), angle=0.0):
        self.fingers: list[pm.Body] = []
        self.motors: list[pm.SimpleMotor] = []
        self.finger_parts: list[list[np.ndarray]] = []
        self.finger_insets: list[list[np.ndarray]] = []
        self.grip_target = FINGER_OPEN
        super().__init__(space, dynamics, position, angle)

    def _add_parts(self, space: pm.Space, dynamics: Dynamics, angle: float) -> list[pm.Constraint]:
        left_upper, left_forearm = _left_finger_parts()
        constraints: list[pm.Constraint] = []
        for side, moment in zip((-1.0, 1.0), _finger_moments(), strict=True):
            # Left finger first; side = -1 on the left.
            if side < 0:
                upper, forearm = left_upper, left_forearm
            else:
                upper, forearm = left_upper * _MIRROR, left_forearm * _MIRROR
            finger = pm.Body(FINGER_MASS, moment)
            # The pivot is given as a world point, so its anchors carry the original's bits.
            pivot_world = self.body.local_to_world((side * FINGER_PIVOT_X, FINGER_PIVOT_Y))
            finger.position = pivot_world
            finger.angle = angle - side * FINGER_OPEN
            shapes = [pm.Poly(finger, upper.tolist()), pm.Poly(finger, forearm.tolist())]
            for shape in shapes:
                shape.friction = FINGER_FRICTION
                shape.filter = self.filter
            space.add(finger, *shapes)
            pivot = pm.PivotJoint(self.body, finger, pivot_world)
            pivot.error_bias = 0.0
            lo, hi = (0.0, FINGER_OPEN) if side < 0 else (-FINGER_OPEN, 0.0)
            limit = pm.RotaryLimitJoint(self.body, finger, lo, hi)
            limit.error_bias = 0.0
            motor = pm.SimpleMotor(self.body, finger, 0.0)
            motor.max_force = dynamics.finger_force
            motor.max_bias = 0.0  # the original's; a motor applies no bias
            constraints += [pivot, limit, motor]
            self.fingers.append(finger)
            self.motors.append(motor)
            parts = [upper, forearm]
            self.finger_parts.append(parts)
            self.finger_insets.append([inset_convex(p, FINGER_INSET) for p in parts])
        return constraints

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
            rate = min(max(rate, -FINGER_MAX_RATE), FINGER_MAX_RATE)
            motor.rate = 0.0 if abs(rate) < FINGER_DEAD_BAND else rate

    def moving_parts(self) -> list[pm.Body]:
        return [*super().moving_parts(), *self.fingers]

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


# In this order everywhere (``EMBODIMENT_NAMES``): xirl derives seeds from an
# embodiment's index, so never reorder; add new embodiments at the end.
EMBODIMENTS: dict[str, type[Embodiment]] = {
    cls.name: cls for cls in (Gripper, Shortstick, Mediumstick, Longstick)
}
