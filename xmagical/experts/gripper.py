"""Expert for the gripper: pick each block up in its fingers and carry it to the goal.

It drives at the nearest block with its fingers open, closes them once the block sits
between them, turns towards the goal and carries the block (fingers closed) until the
block is inside, then lets go, backs off and fetches the next one.
"""

from __future__ import annotations

import math

import numpy as np

from xmagical.experts.base import Policy
from xmagical.experts.control import Steering, drive_to, heading_towards, wrap
from xmagical.experts.noise import ExpertNoise
from xmagical.experts.scene import SceneView

GRASP_DIST = 0.38  # robot centre to block centre once the block is in the mouth
PRE_GRASP = 0.55  # where the gripper lines up before driving its fingers round a block
HOLD_DIST = 0.45  # beyond this the block has slipped out
OPEN, CLOSED = -1.0, 1.0
CARRY_Y = 1.05  # aim the carried block at the top wall
STUCK_STEPS = 8
GOAL_SLOTS = (-0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8)


class GripperExpert(Policy):
    """State machine over phases: approach, aim, insert, grasp, carry, release."""

    def __init__(self, noise: float, steering: Steering | None = None) -> None:
        self.noise = ExpertNoise(noise)
        self.steering = steering or Steering(kp=0.2, kd=0.01)

    def reset(self, env, rng: np.random.Generator) -> None:
        self.rng = rng
        self.noise.reset(rng)
        self.target: int | None = None
        self.phase = "plan"
        self.timer = 0
        self.prev_angle: float | None = None
        self.history: list[tuple[float, float, float]] = []
        self.unstick = 0

    def _stuck(self, pose: tuple[float, float, float]) -> bool:
        """No progress over the last STUCK_STEPS steps (jammed against a wall or block)."""
        self.history = (self.history + [pose])[-STUCK_STEPS:]
        if len(self.history) < STUCK_STEPS or self.phase == "grasp":
            return False
        (x0, y0, a0), (x1, y1, a1) = self.history[0], self.history[-1]
        return math.hypot(x1 - x0, y1 - y0) < 0.03 and abs(a1 - a0) < 0.1

    def act(self, env) -> np.ndarray:
        scene = SceneView(env, self.prev_angle)
        self.prev_angle = scene.robot_pose[2]
        if self.unstick == 0 and self._stuck(scene.robot_pose):
            self.unstick, self.history = 4, []
            self.noise.detour = None
        if self.unstick > 0:  # back out and let go, then start this block over
            self.unstick -= 1
            self.phase = "plan" if self.unstick == 0 else self.phase
            a0, a1, a2 = -1.0, 0.0, OPEN
        else:
            a0, a1, a2 = self._act(scene)
        return self.noise.perturb(np.array([a0, a1, a2], dtype=np.float32))

    def _slot(self, scene: SceneView, bx: float) -> float:
        """The x to carry a block up at: near its own, clear of blocks already delivered."""
        taken = [scene.debris_xy[i][0] for i, done in enumerate(scene.in_goal) if done]
        free = [s for s in GOAL_SLOTS if all(abs(s - t) > 0.3 for t in taken)] or [bx]
        return min(free, key=lambda s: abs(s - bx))

    def _plan(self, scene: SceneView) -> None:
        x, y, _ = scene.robot_pose
        todo = scene.not_in_goal()
        dist = [math.hypot(scene.debris_xy[i][0] - x, scene.debris_xy[i][1] - y) for i in todo]
        self.target = todo[int(np.argmin(dist))]
        if len(todo) > 1 and self.noise.wander():
            self.target = todo[int(self.rng.integers(len(todo)))]
        self.phase = "approach"
        self.noise.maybe_detour((-0.6, 0.6), (-0.6, -0.2))

    def _act(self, scene: SceneView) -> tuple[float, float, float]:
        if not scene.not_in_goal():
            return 0.0, 0.0, OPEN  # solved: let go and stand still
        if self.phase == "plan" or (
            self.target is not None and scene.in_goal[self.target] and self.phase != "release"
        ):
            if self.phase in ("carry", "grasp", "insert"):
                self.phase, self.timer = "release", 0
            else:
                self._plan(scene)
        x, y, angle = scene.robot_pose
        omega = scene.robot_omega
        bx, by = scene.debris_xy[self.target]
        dist = math.hypot(bx - x, by - y)
        if self.phase == "approach":
            detour = self.noise.detour
            if detour is not None:
                if math.hypot(detour[0] - x, detour[1] - y) < 0.1:
                    self.noise.detour = None
                a0, a1 = drive_to(scene.robot_pose, omega, detour, self.steering)
                return a0, a1, OPEN
            if dist < PRE_GRASP + 0.08:
                self.phase, self.timer = "aim", 0
            else:
                # A pre-grasp point on the line from here to the block.
                ux, uy = (bx - x) / dist, (by - y) / dist
                pre = (bx - PRE_GRASP * ux, by - PRE_GRASP * uy)
                a0, a1 = drive_to(scene.robot_pose, omega, pre, self.steering)
                return a0, a1, OPEN
        err = wrap(heading_towards(x, y, bx, by) - angle)
        if self.phase == "aim":  # face the block squarely: the mouth is barely wider
            self.timer += 1
            if abs(err) < 0.06 and abs(omega) < 0.3:
                self.phase = "insert"
            elif self.timer > 12:  # jammed against something: back away and retry
                self.phase, self.timer = "approach", 0
                return -1.0, 0.0, OPEN
            else:
                return 0.0, self.steering.turn(err, omega), OPEN
        if self.phase == "insert":
            if dist < GRASP_DIST:
                self.phase, self.timer = "grasp", 0
            elif abs(err) > 0.25 or dist > PRE_GRASP + 0.2:
                self.phase = "approach"  # knocked it aside: line up again
                return -0.5, 0.0, OPEN
            else:
                return 0.5, self.steering.turn(err, omega), OPEN
        if self.phase == "grasp":
            self.timer += 1
            if self.timer >= 4:
                self.phase = "carry"
            return 0.0, 0.0, CLOSED
        if self.phase == "carry":
            if dist > HOLD_DIST:  # dropped it: open up and try again
                self.phase = "approach"
                return -0.5, 0.0, OPEN
            a0, a1 = drive_to(
                scene.robot_pose, omega, (self._slot(scene, bx), CARRY_Y), self.steering
            )
            return a0, a1, CLOSED
        # release: open the fingers and back away from the goal
        self.timer += 1
        if self.timer >= 4:
            self.phase = "plan"
        return -1.0, 0.0, OPEN
