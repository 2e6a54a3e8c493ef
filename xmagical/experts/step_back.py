"""What a demonstrator does once the task is done: step back, then move anywhere.

A scripted demo stops the moment the last block is in, with the robot at the goal
zone's edge, and so does every demo's final frame; an encoder can then read "the
robot is up at the goal" as "done". Recording a few steps more, with the robot
backing out and driving to a random spot of the arena (below the blocks or in the
goal zone among them, fingers open), shows the finished scene with the robot
anywhere, so only the blocks mark it (docs/experts.md, "After the task").
"""

from __future__ import annotations

import math

import numpy as np

from xmagical.experts.base import Policy
from xmagical.experts.control import Steering, drive_to
from xmagical.experts.noise import TOP_SPEED_A0
from xmagical.experts.scene import SceneView

ARRIVED = 0.08  # stand still this close to the chosen spot
SPOT_X = (-0.8, 0.8)
SPOT_Y = (-0.8, 0.95)  # clear of the walls; the goal zone is y >= 0.76
OPEN = -1.0  # the gripper's third action: fingers open
BACK_OUT_STEPS = 3
LET_GO_STEPS = 8  # the gripper stands while its fingers open, or it drags the block out


class StepBack(Policy):
    """Back out, drive to a random spot of the arena, then stand still."""

    def __init__(self, action_dim: int, steering: Steering | None = None) -> None:
        self.action_dim = action_dim
        self.steering = steering or Steering(kp=0.2, kd=0.01)

    def reset(self, env, rng: np.random.Generator) -> None:
        self.rng = rng
        self.spot = (float(rng.uniform(*SPOT_X)), float(rng.uniform(*SPOT_Y)))
        self.prev_angle: float | None = None
        self.let_go = LET_GO_STEPS if self.action_dim > 2 else 0
        self.steps = 0

    def act(self, env) -> np.ndarray:
        scene = SceneView(env, self.prev_angle)
        pose, omega = scene.robot_pose, scene.robot_omega
        self.prev_angle = pose[2]
        action = np.zeros(self.action_dim, dtype=np.float32)
        if self.action_dim > 2:
            action[2] = OPEN
        t, self.steps = self.steps, self.steps + 1
        if t < self.let_go:
            pass  # fingers opening
        elif t < self.let_go + BACK_OUT_STEPS:  # straight back first: a turn near the
            action[0] = -0.5 * TOP_SPEED_A0  # goal swings the blade or fingers across blocks
        elif math.hypot(self.spot[0] - pose[0], self.spot[1] - pose[1]) > ARRIVED:
            a0, a1 = drive_to(pose, omega, self.spot, self.steering, reverse_ok=True)
            action[0], action[1] = TOP_SPEED_A0 * a0, a1
        return action
