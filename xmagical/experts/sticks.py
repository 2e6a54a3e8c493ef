"""Expert for the stick robots: plough debris straight up into the goal.

The blade pushes every block it meets, so the expert groups blocks that fit on the
blade together: the longstick sweeps all three at once, the mediumstick takes one or
two at a time, the shortstick one. For each group it backs out below the debris row,
drives to a staging point under the group's centre, turns to face the goal and pushes,
steering to keep the group centred on the blade (which also balances the load about
the robot's centre: an off-centre load can out-torque the 1 N*m turning joint).
"""

from __future__ import annotations

import math

import numpy as np

from xmagical.experts.base import Policy
from xmagical.experts.control import Steering, drive_to, wrap
from xmagical.experts.noise import ExpertNoise
from xmagical.experts.scene import SceneView

STAGE_GAP = 0.38  # staging point this far below the group's centre
BACK_CLEAR = 0.28  # reverse until the blade can turn without touching the row
ARENA_X = 1.1
REVERSE_TILT = 0.3  # rad
REVERSE_TILT_MAX_LENGTH = 0.5
TILT_BELOW_Y = 0.55


class StickExpert(Policy):
    """State machine over phases: back, goto, align, push."""

    def __init__(
        self, length: float, noise: float, steering: Steering, sweep: bool = False
    ) -> None:
        self.length = length
        # sweep: no staging manoeuvre; steer towards the group's centre while driving
        # up. A 1.6-long blade cannot turn near the row without hitting walls or debris.
        self.sweep = sweep
        self.noise = ExpertNoise(noise)
        self.steering = steering
        # Blocks are grouped when their centres sit 0.06 inside both blade ends.
        self.max_span = length - 0.12
        # The blade's centre keeps its ends off the walls.
        self.max_x = ARENA_X - length / 2 - 0.08

    def reset(self, env, rng: np.random.Generator) -> None:
        self.rng = rng
        self.noise.reset(rng)
        self.group: list[int] = []
        self.phase = "plan"
        self.stall = 0
        self.best_y = -math.inf
        self.prev_angle: float | None = None
        # A demonstrator's habit: how far below the row it lines up (noise > 0 varies it).
        self.stage_gap = STAGE_GAP + self.noise.habit(0.3)

    # -- planning ----------------------------------------------------------------------
    def _groups(self, scene: SceneView, todo: list[int]) -> list[list[int]]:
        order = sorted(todo, key=lambda i: scene.debris_xy[i][0])
        groups: list[list[int]] = []
        for i in order:
            if groups:
                g = groups[-1]
                xs = [scene.debris_xy[j][0] for j in g] + [scene.debris_xy[i][0]]
                ys = [scene.debris_xy[j][1] for j in g] + [scene.debris_xy[i][1]]
                if max(xs) - min(xs) <= self.max_span and max(ys) - min(ys) < 0.15:
                    g.append(i)
                    continue
            groups.append([i])
        return groups

    def _plan(self, scene: SceneView) -> None:
        todo = scene.not_in_goal()
        groups = self._groups(scene, todo)
        if self.max_span > 0.4 and self.length < 1.0:
            # Mediumstick: a pair fits, but it takes one or two as is nearest.
            groups = self._split_pairs(scene, groups)
        self.group = self._first_of_shortest_tour(scene, groups)
        if len(groups) > 1 and self.noise.wander():  # sometimes not the nearest group
            self.group = groups[int(self.rng.integers(len(groups)))]
        self.phase = "back"
        row = min(y for _, y in scene.debris_xy)
        if self.sweep:  # the long blade only hesitates: it backs off a little first
            self.noise.maybe_detour((-0.15, 0.15), (-0.95, -0.7))
        else:
            self.noise.maybe_detour((-0.7, 0.7), (-0.9, max(-0.8, row - 0.45)))

    def _first_of_shortest_tour(self, scene: SceneView, groups: list[list[int]]) -> list[int]:
        """The groups lie along a row, so the shortest tour heads for the row's nearer end
        first and sweeps to the far one: the next group is the nearest one on the way."""
        rx = scene.robot_pose[0]
        centres = [self._centre(scene, g)[0] for g in groups]
        lo, hi = min(centres), max(centres)
        towards_lo = abs(rx - lo) <= abs(rx - hi)
        on_the_way = [c <= rx if towards_lo else c >= rx for c in centres]
        candidates = [i for i, ok in enumerate(on_the_way) if ok] or range(len(groups))
        return groups[min(candidates, key=lambda i: abs(centres[i] - rx))]

    def _split_pairs(self, scene: SceneView, groups: list[list[int]]) -> list[list[int]]:
        out = []
        for g in groups:
            if len(g) <= 2:
                out.append(g)
            else:  # three in a row: a pair and a single, pair on the robot's side
                rx = scene.robot_pose[0]
                left, right = g[:2], g[1:]
                pick = min((left, right), key=lambda p: abs(self._centre(scene, p)[0] - rx))
                out.append(pick)
                out.append([i for i in g if i not in pick])
        return out

    def _centre(self, scene: SceneView, group: list[int]) -> tuple[float, float]:
        xs = [scene.debris_xy[i][0] for i in group]
        ys = [scene.debris_xy[i][1] for i in group]
        cx = 0.5 * (min(xs) + max(xs))
        return max(-self.max_x, min(self.max_x, cx)), min(ys)

    # -- acting ------------------------------------------------------------------------
    def act(self, env) -> np.ndarray:
        scene = SceneView(env, self.prev_angle)
        self.prev_angle = scene.robot_pose[2]
        a0, a1 = self._act(scene)
        return self.noise.perturb(np.array([a0, a1], dtype=np.float32))

    def _act(self, scene: SceneView) -> tuple[float, float]:
        if not scene.not_in_goal():
            return 0.0, 0.0  # solved: stand still
        if self.phase != "plan" and all(scene.in_goal[i] for i in self.group):
            self.phase = "plan"
        if self.phase == "plan":
            self._plan(scene)
        x, y, angle = scene.robot_pose
        omega = scene.robot_omega
        cx, cy = self._centre(scene, self.group)
        stage = (cx, cy - self.stage_gap)
        detour = self.noise.detour
        if self.phase == "back":
            if detour is not None and (y < cy - 0.25 or self.sweep):
                if math.hypot(detour[0] - x, detour[1] - y) < 0.08:
                    self.noise.detour = None
                else:
                    return drive_to(scene.robot_pose, omega, detour, self.steering, reverse_ok=True)
            if y > cy - BACK_CLEAR and abs(x - cx) > 0.05:
                # Above the row, off the group: reverse down before crossing, the rear
                # turned a little towards the group (a short blade stays clear of the
                # neighbours in its slot), so the way to the staging point needs no
                # turn on the spot.
                clear = y < TILT_BELOW_Y
                tilt = REVERSE_TILT if clear and self.length <= REVERSE_TILT_MAX_LENGTH else 0.0
                want = math.copysign(tilt, cx - x)
                return -1.0, self.steering.turn(wrap(want - angle), omega)
            self.phase = "push" if self.sweep else "goto"
            self.stall, self.best_y = 0, y
        if self.phase == "goto":
            if math.hypot(stage[0] - x, stage[1] - y) < 0.06 or (
                abs(x - cx) < 0.05 and y > stage[1] - 0.02
            ):
                self.phase = "align"
            else:
                return drive_to(scene.robot_pose, omega, stage, self.steering, reverse_ok=True)
        if self.phase == "align":
            err = wrap(-angle)
            if abs(err) < 0.25:  # the push steers out the rest
                self.phase = "push"
                self.stall, self.best_y = 0, y
            else:
                return 0.0, self.steering.turn(err, omega)
        # push: keep the group centred on the blade, facing the goal.
        lateral = cx - x
        limit = 0.6 if y < cy - 0.2 else 0.3  # steer harder before touching the row
        want = max(-limit, min(limit, -2.5 * lateral))
        if y > self.best_y + 0.01:
            self.stall, self.best_y = 0, y
        else:
            self.stall += 1
        if self.stall > 6 or abs(lateral) > self.length / 2:
            self.phase = "plan"  # lost the group or stuck: back off and re-plan
        return 1.0, self.steering.turn(wrap(want - angle), omega)
