"""A read-only snapshot of what the experts look at in the unwrapped env."""

from __future__ import annotations

STEP_HZ = 8.0  # env steps per second


class SceneView:
    """Robot pose and spin, debris positions and which debris are already in the goal.

    The spin is the heading change since ``prev_angle`` (the last step's), per second:
    the body's own angular velocity is no guide, since at a1 = 0 the light sticks keep
    a +-0.5 rad/s limit cycle that flips sign every substep (in the original too).
    """

    def __init__(self, env, prev_angle: float | None = None) -> None:
        body = env.robot.body
        self.robot_pose = (body.position.x, body.position.y, body.angle)
        self.robot_omega = 0.0 if prev_angle is None else (body.angle - prev_angle) * STEP_HZ
        self.debris_xy = [(d.body.position.x, d.body.position.y) for d in env.debris]
        self.in_goal = [d.in_goal() for d in env.debris]
        self.robot = env.robot

    def not_in_goal(self) -> list[int]:
        return [i for i, done in enumerate(self.in_goal) if not done]
