"""SweepToTop: push the three debris into the goal zone at the top of the arena."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk as pm

from xmagical import palette
from xmagical.drawing import Polygon, to_world
from xmagical.embodiments import EMBODIMENTS, Embodiment
from xmagical.errors import XMagicalError
from xmagical.physics import (
    PHYS_DT,
    PHYS_SUBSTEPS,
    add_goal_sensor,
    add_ground_friction,
    make_space,
)
from xmagical.render import GOAL_BOUNDS, VIEWS, Renderer
from xmagical.shapes import DEBRIS_SHAPES, DebrisShape
from xmagical.variants import VARIANTS, Scene, sample_scene

DEBRIS_MASS = 0.01
DEBRIS_FRICTION = 0.5
D_MAX = 2.0 * math.sqrt(2.0)  # normaliser of the distances in the state vector
ROBOT_START = (0.0, -0.6)
OBSERVATIONS = ("state", "pixels")
DEFAULT_RESOLUTION = 384


def _choice(kind: str, value: str, allowed: tuple[str, ...] | list[str]) -> str:
    for name in allowed:
        if name.lower() == str(value).lower():
            return name
    raise XMagicalError(f"unknown {kind} {value!r}; allowed: {', '.join(allowed)}")


class Debris:
    """One block: its body, its collision shapes and what it looks like."""

    def __init__(self, space: pm.Space, shape: DebrisShape, xy, colour: str, scene: Scene):
        if shape.hull is not None:
            self.body = pm.Body(DEBRIS_MASS, pm.moment_for_poly(DEBRIS_MASS, shape.hull.tolist()))
        else:
            self.body = pm.Body()  # mass on the shapes: pymunk derives mass and moment
        self.body.position = xy
        self.body.angle = 0.0
        if shape.circle_radius is not None:
            self.shapes: list[pm.Shape] = [pm.Circle(self.body, shape.circle_radius)]
        elif shape.box_side is not None:
            side = shape.box_side
            self.shapes = [pm.Poly.create_box(self.body, (side, side), radius=shape.bevel)]
        else:
            self.shapes = [pm.Poly(self.body, p.tolist(), radius=shape.bevel) for p in shape.pieces]
        for s in self.shapes:
            s.friction = DEBRIS_FRICTION
        if shape.hull is None:
            for s in self.shapes:
                s.mass = DEBRIS_MASS / len(self.shapes)
        space.add(self.body, *self.shapes)
        add_ground_friction(
            space, self.body, scene.dynamics.debris_pos_force, scene.dynamics.debris_rot_force
        )
        self.outline = shape.outline
        self.fill = palette.DEBRIS_FILL[colour]
        self.edge = palette.DEBRIS_OUTLINE[colour]

    def in_goal(self) -> bool:
        """Every sub-shape's axis-aligned box lies inside the goal box (the original's test)."""
        left, bottom, right, top = GOAL_BOUNDS
        for s in self.shapes:
            bb = s.bb
            if bb.left < left or bb.right > right or bb.bottom < bottom or bb.top > top:
                return False
        return True

    def polygon(self) -> Polygon:
        x, y = self.body.position
        return Polygon(to_world(self.outline, x, y, self.body.angle), self.fill, self.edge)


class SweepToTopEnv(gym.Env):
    """X-MAGICAL's SweepToTop: an agent pushes three debris into the pink zone at the top.

    ## Observation
    ``state``: float32 vector (16 values; 17 for the gripper):

    | index | content                                              |
    |-------|------------------------------------------------------|
    | 0-1   | robot x, y                                           |
    | 2-7   | (x, y) of debris 1, 2, 3                             |
    | 8-9   | cos, sin of the robot's angle (0 faces the goal)     |
    | 10-12 | distance robot to debris i / (2 sqrt 2)              |
    | 13-15 | abs(1 - y_i) / (2 sqrt 2)                            |
    | 16    | gripper only: finger width, 1 open, 0 closed         |

    ``pixels``: uint8 (resolution, resolution, 3) render of the env's view.

    ## Action
    Box(-1, 1) float32 (values outside are clipped): a0 forward speed (saturates at
    0.8), a1 turn (counter-clockwise positive), and for the gripper a2 grip (<= 0
    open, >= 0.393 closed).

    ## Reward and episode end
    Each step: the fraction of debris entirely in the goal, in {0, 1/3, 2/3, 1};
    ``info["eval_score"]`` holds the same fraction. The task never terminates; the
    registered envs truncate at 100 steps (50 for the longstick).

    ## Example
    >>> import gymnasium, xmagical
    >>> env = gymnasium.make("xmagical/SweepToTop-Longstick-State-Allo-TestLayout-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(
        self,
        embodiment: str = "longstick",
        observation: str = "state",
        view: str = "allo",
        variant: str = "TestLayout",
        resolution: int = DEFAULT_RESOLUTION,
        render_mode: str | None = None,
    ) -> None:
        self.embodiment = _choice("embodiment", embodiment, list(EMBODIMENTS))
        self.observation = _choice("observation", observation, OBSERVATIONS)
        self.view = _choice("view", view, VIEWS)
        self.variant = VARIANTS[_choice("variant", variant, list(VARIANTS))]
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise XMagicalError(f"unknown render_mode {render_mode!r}; allowed: rgb_array")
        if not isinstance(resolution, int | np.integer) or resolution < 16:
            raise XMagicalError(f"resolution must be an integer >= 16, got {resolution!r}")
        self.render_mode = render_mode
        self.resolution = int(resolution)
        self._robot_cls = EMBODIMENTS[self.embodiment]
        self.action_dim = self._robot_cls.action_dim
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.action_dim,), np.float32)
        if self.observation == "state":
            dim = 16 + (1 if self.action_dim == 3 else 0)
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        else:
            shape = (self.resolution, self.resolution, 3)
            self.observation_space = gym.spaces.Box(0, 255, shape, np.uint8)
        self._renderers: dict[int, Renderer] = {}
        self.space: pm.Space | None = None
        self.robot: Embodiment | None = None
        self.debris: list[Debris] = []
        self.scene: Scene | None = None

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.scene = sample_scene(self.variant, self.np_random)
        self.space = make_space()
        add_goal_sensor(self.space)
        self.debris = [
            Debris(self.space, DEBRIS_SHAPES[shape], xy, colour, self.scene)
            for xy, shape, colour in zip(
                self.scene.debris_xy,
                self.scene.debris_shapes,
                self.scene.debris_colours,
                strict=True,
            )
        ]
        # Entity order matches the original: walls, goal, debris, the robot last.
        self.robot = self._robot_cls(self.space, self.scene.dynamics, ROBOT_START, 0.0)
        return self._observe(), {"eval_score": self.eval_score()}

    def step(self, action):
        if self.space is None or self.robot is None:
            raise XMagicalError("call reset() before step()")
        self.robot.set_action(self._check_action(action))
        robot, space = self.robot, self.space
        for _ in range(PHYS_SUBSTEPS):
            robot.update()
            space.step(PHYS_DT)
        score = self.eval_score()
        return self._observe(), score, False, False, {"eval_score": score}

    def render(self):
        if self.render_mode == "rgb_array":
            return self.render_view(self.view)
        return None

    # -- helpers -----------------------------------------------------------------------
    def _check_action(self, action) -> np.ndarray:
        try:
            arr = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise XMagicalError(f"action must be numeric, got {action!r}") from exc
        if arr.shape != (self.action_dim,) or np.ndim(action) > 1:
            raise XMagicalError(
                f"action for {self.embodiment} must have shape ({self.action_dim},), "
                f"got {np.shape(action)}"
            )
        if not np.all(np.isfinite(arr)):
            raise XMagicalError(f"action must be finite, got {arr.tolist()}")
        return np.clip(arr, -1.0, 1.0)

    def place(
        self, debris_xy: list[tuple[float, float]], robot_pose: tuple[float, float, float]
    ) -> None:
        """Sets the scene by hand: debris at ``debris_xy`` (angle 0), the robot at
        ``robot_pose`` (x, y, angle; 0 faces the goal), everything at rest. For probing
        what a reward pays for in chosen states; nothing is stepped, so overlaps are
        the caller's to avoid. The observation, render and ``eval_score`` follow."""
        if self.space is None or self.robot is None:
            raise XMagicalError("call reset() before place()")
        if len(debris_xy) != len(self.debris):
            raise XMagicalError(f"place() needs {len(self.debris)} debris positions")
        for debris, xy in zip(self.debris, debris_xy, strict=True):
            debris.body.position = xy
            debris.body.angle = 0.0
            debris.body.velocity, debris.body.angular_velocity = (0.0, 0.0), 0.0
        self.robot.place(*robot_pose)
        # The goal test reads the shapes' boxes, and queries the space's index.
        for body in [*(d.body for d in self.debris), *self.robot.moving_parts()]:
            self.space.reindex_shapes_for_body(body)

    def eval_score(self) -> float:
        """Fraction of debris entirely inside the goal zone."""
        return sum(d.in_goal() for d in self.debris) / len(self.debris)

    def state_vector(self) -> np.ndarray:
        robot = self.robot
        rx, ry = robot.body.position
        angle = robot.body.angle
        xy = [tuple(d.body.position) for d in self.debris]
        values = [rx, ry]
        for x, y in xy:
            values += [x, y]
        values += [math.cos(angle), math.sin(angle)]
        values += [math.hypot(x - rx, y - ry) / D_MAX for x, y in xy]
        values += [abs(1.0 - y) / D_MAX for _, y in xy]
        values += robot.extra_state()
        return np.array(values, dtype=np.float32)

    def render_view(self, view: str = "allo", resolution: int | None = None) -> np.ndarray:
        """Render the current scene from ``view`` at ``resolution`` (default: the env's)."""
        if self.robot is None or self.scene is None:
            raise XMagicalError("call reset() before rendering")
        view = _choice("view", view, VIEWS)
        res = self.resolution if resolution is None else int(resolution)
        renderer = self._renderers.get(res)
        if renderer is None:
            renderer = self._renderers[res] = Renderer(res)
        polygons = [d.polygon() for d in self.debris] + self.robot.polygons()
        body = self.robot.body
        pose = (body.position.x, body.position.y, body.angle)
        return renderer.render(self.scene.goal_colour, polygons, view, pose)

    def _observe(self) -> np.ndarray:
        if self.observation == "state":
            return self.state_vector()
        return self.render_view(self.view)
