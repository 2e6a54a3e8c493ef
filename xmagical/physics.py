"""The pymunk world of the original benchmark: space settings, walls, ground friction.

Every constant below is the original's. It ran Chipmunk 7.0.2 through pymunk 5.6;
pymunk 7 wraps a later Chipmunk 7 with the same solver, so the same bodies, shapes and
constraints, added in the same order (the solver's order), give the same trajectories,
but for the few differences docs/xmagical.md ("Fidelity") lists.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymunk as pm

# Bumped whenever the same actions stop giving the same motion or pictures, so data made
# on another version is not mixed in: 1 was the model before the eyes, finger moments
# and solver order were made the original's; 2 replays the original (docs/xmagical.md,
# "Fidelity").
PHYSICS_VERSION = 2

CONTROL_HZ = 8
PHYS_SUBSTEPS = 10
PHYS_DT = 1.0 / (CONTROL_HZ * PHYS_SUBSTEPS)  # 1/80 s; one env step is 0.125 s
SOLVER_ITERATIONS = 10
COLLISION_SLOP = 0.01

ARENA_HALF = 1.1
WALL_RADIUS = 1.0  # centre lines at +-2.1, so the inner faces sit at +-1.1
WALL_FRICTION = 0.8

ROBOT_GROUP = 1  # shape-filter group: robot parts never collide with each other


@dataclass(frozen=True)
class Dynamics:
    """The five joint force limits TestDynamics randomises (defaults: the original's)."""

    robot_pos_force: float = 5.0
    robot_rot_force: float = 1.0
    finger_force: float = 4.0
    debris_pos_force: float = 1.5
    debris_rot_force: float = 0.1


def make_space() -> pm.Space:
    space = pm.Space()
    space.gravity = (0.0, 0.0)
    space.damping = 1.0
    space.iterations = SOLVER_ITERATIONS
    space.collision_slop = COLLISION_SLOP
    space.sleep_time_threshold = float("inf")
    add_walls(space)
    return space


def add_walls(space: pm.Space) -> None:
    """Four thick segments on a static body of their own, added top, right, bottom, left
    as the original's (the order in which shapes are added orders the contacts)."""
    c = ARENA_HALF + WALL_RADIUS
    corners = [(-c, c), (c, c), (c, -c), (-c, -c)]
    body = pm.Body(body_type=pm.Body.STATIC)
    walls = []
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        seg = pm.Segment(body, a, b, WALL_RADIUS)
        seg.friction = WALL_FRICTION
        seg.elasticity = 0.0
        walls.append(seg)
    space.add(body, *walls)


GOAL_CENTRE = (0.0, 0.96)
GOAL_SIZE = (2.4, 0.4)  # the goal box: x in [-1.2, 1.2], y in [0.76, 1.16]


def add_goal_sensor(space: pm.Space) -> None:
    """The goal zone as a static sensor box: it touches nothing, but the original has it
    in the space, between the walls and the debris."""
    body = pm.Body(body_type=pm.Body.STATIC)
    body.position = GOAL_CENTRE
    box = pm.Poly.create_box(body, GOAL_SIZE)
    box.sensor = True
    box.friction = 0.0
    space.add(body, box)


def add_ground_friction(
    space: pm.Space, body: pm.Body, max_force: float, max_torque: float
) -> None:
    """Top-down friction: velocity-only joints to the static body, capped in force."""
    pivot = pm.PivotJoint(space.static_body, body, (0.0, 0.0), (0.0, 0.0))
    pivot.max_bias = 0.0
    pivot.max_force = max_force
    gear = pm.GearJoint(space.static_body, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = max_torque
    space.add(pivot, gear)
