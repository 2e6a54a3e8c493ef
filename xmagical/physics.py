"""The pymunk world of the original benchmark: space settings, walls, ground friction.

Every constant below is the spec's ("Physics"); the original ran Chipmunk 7 through
pymunk 5.6, and pymunk 7 wraps the same solver, so the same constraints give the
same trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymunk as pm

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
    c = ARENA_HALF + WALL_RADIUS
    corners = [(-c, -c), (c, -c), (c, c), (-c, c)]
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        seg = pm.Segment(space.static_body, a, b, WALL_RADIUS)
        seg.friction = WALL_FRICTION
        seg.elasticity = 0.0
        space.add(seg)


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
