"""Does the learned reward's optimum finish the task? Hand-placed X-MAGICAL scenes.

A reward can follow task progress on demos and still pay as much for a wrong end
state as for the right one (the robot parked in the goal zone beside two blocks, say).
RL finds such an optimum. This check places the blocks and the robot by hand in every
way to have two of three blocks in (the robot below them, parked in the goal zone,
fetching the third, ...), the robot parked in the goal zone with fewer blocks in (where
a TCC-rewarded policy was seen to settle), and every way to have all three in (the
robot in the goal zone, below them, aside), renders each scene as the demos were
rendered, and scores it with the reward. Its figure is the **finish margin**: the
reward of the worst finished scene minus that of the best unfinished one. Positive
means the reward's optimum is the task (docs/design/reward.md, "Scenes").

Every scene comes in its mirror image too (x -> -x), so a reward biased to one side
cannot hide. A scene whose robot cannot be placed without touching a block or a wall
(the longstick parked in the goal zone beside three blocks, say) slides along its
``slide`` direction until it fits, and is left out for that body if it never does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import xmagical
from xirl_core.reward.model import RewardModel

GOAL_Y = 0.96  # the goal zone's centre line: a block here is in
ROW_Y = 0.0  # where a TestLayout row may start
LEFT_SLOT, MID_SLOT, RIGHT_SLOT = -0.8, 0.16, 0.64
MIRRORED = " (mirrored)"  # the suffix of a mirror image's name
SLIDE_STEP, SLIDE_TRIES = 0.02, 40
WALL_GAP = 0.02  # placed robots keep this far from the walls
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Scene:
    """Three block centres and candidate robot poses (x, y, angle; 0 faces the goal),
    tried in order, each slid by ``slide`` until the robot touches nothing."""

    name: str
    blocks: tuple[tuple[float, float], ...]
    poses: tuple[Pose, ...]
    slide: tuple[float, float] = (0.0, -SLIDE_STEP)

    def mirrored(self) -> Scene:
        return Scene(
            f"{self.name}{MIRRORED}",
            tuple((-x, y) for x, y in self.blocks),
            tuple((-x, y, -a) for x, y, a in self.poses),
            (-self.slide[0], self.slide[1]),
        )


UP, SIDEWAYS = 0.0, math.pi / 2  # sideways: the gripper's fingers then fit in the zone
TWO_IN = ((MID_SLOT, GOAL_Y), (RIGHT_SLOT, GOAL_Y), (LEFT_SLOT, ROW_Y))
THREE_IN = ((MID_SLOT, GOAL_Y), (RIGHT_SLOT, GOAL_Y), (LEFT_SLOT, GOAL_Y))
START = (0.0, -0.6, UP)
ASIDE = (0.4, -0.3, UP)
LEFT, RIGHT = (-SLIDE_STEP, 0.0), (SLIDE_STEP, 0.0)

ALL_ROW = ((LEFT_SLOT, ROW_Y), (MID_SLOT, ROW_Y), (RIGHT_SLOT, ROW_Y))
ONE_IN = ((MID_SLOT, GOAL_Y), (RIGHT_SLOT, ROW_Y), (LEFT_SLOT, ROW_Y))
SPLIT_IN = ((-0.64, GOAL_Y), (RIGHT_SLOT, GOAL_Y), (MID_SLOT, ROW_Y))
HALF_WAY = ((MID_SLOT, GOAL_Y), (RIGHT_SLOT, GOAL_Y), (LEFT_SLOT, 0.45))
PACKED_IN = ((-0.1, GOAL_Y), (0.3, GOAL_Y), (0.7, GOAL_Y))


def _parked(x: float) -> tuple[Pose, Pose]:
    return (x, GOAL_Y, UP), (x, 0.9, SIDEWAYS)


UNFINISHED: tuple[Scene, ...] = (
    Scene("0 in, robot at the start", ALL_ROW, (START,)),
    Scene("0 in, robot parked in the goal zone", ALL_ROW, _parked(0.0), LEFT),
    Scene("1 in, robot below it", ONE_IN, ((MID_SLOT, 0.8, UP),)),
    Scene("1 in, robot parked in the goal zone", ONE_IN, _parked(-0.3), LEFT),
    Scene("2 in, robot below them", TWO_IN, ((0.4, 0.8, UP),)),
    Scene("2 in, robot parked in the goal zone", TWO_IN, _parked(-0.3), LEFT),
    Scene("2 in, robot parked between them", SPLIT_IN, _parked(0.0), LEFT),
    Scene("2 in, robot fetching the 3rd", TWO_IN, ((LEFT_SLOT, -0.25, UP),)),
    Scene("2 in, 3rd half way up", HALF_WAY, ((LEFT_SLOT, 0.27, UP),)),
    Scene("2 in, robot aside", TWO_IN, (ASIDE,)),
    Scene("2 in, robot at the start", TWO_IN, (START,)),
)
FINISHED: tuple[Scene, ...] = (
    Scene("3 in, robot below the 2", THREE_IN, ((0.4, 0.8, UP),)),
    Scene("3 in, robot below the 3rd", THREE_IN, ((LEFT_SLOT, 0.8, UP),)),
    Scene("3 in, robot parked between them", THREE_IN, _parked(-0.32), LEFT),
    Scene("3 in, packed, robot in the goal zone", PACKED_IN, _parked(-0.6), LEFT),
    Scene("3 in, robot aside", THREE_IN, (ASIDE,)),
    Scene("3 in, robot at the start", THREE_IN, (START,)),
)


def all_scenes() -> list[tuple[Scene, bool]]:
    """(scene, finished) for every scene and its mirror image."""
    out = []
    for scenes, finished in ((UNFINISHED, False), (FINISHED, True)):
        for scene in scenes:
            out += [(scene, finished), (scene.mirrored(), finished)]
    return out


def _touches(env) -> bool:
    """Whether any robot shape overlaps a block or a wall (robot parts never collide)."""
    robot_bodies = set(env.robot.moving_parts())
    for shape in env.space.shapes:
        if shape.body not in robot_bodies:
            continue
        for hit in env.space.shape_query(shape):
            if not hit.shape.sensor and hit.shape.body not in robot_bodies:
                return True
    return False


def _inside_arena(env, pose: Pose) -> Pose:
    """``pose`` (where the robot was just placed) moved sideways the least that keeps the
    whole robot inside the walls (not up or down: a robot that does not fit in the goal
    zone is not parked there)."""
    robot_bodies = set(env.robot.moving_parts())
    boxes = [s.bb for s in env.space.shapes if s.body in robot_bodies]
    x, y, angle = pose
    half = xmagical.physics.ARENA_HALF - WALL_GAP
    x += max(0.0, -half - min(b.left for b in boxes)) - max(0.0, max(b.right for b in boxes) - half)
    return x, y, angle


def place_scene(env, scene: Scene) -> bool:
    """Sets ``scene`` in ``env`` (reset already); False if the robot fits nowhere."""
    for pose in scene.poses:
        env.place(list(scene.blocks), pose)
        x, y, angle = _inside_arena(env, pose)
        for k in range(SLIDE_TRIES):
            env.place(list(scene.blocks), (x + k * scene.slide[0], y + k * scene.slide[1], angle))
            if not _touches(env):
                return True
    return False


def render_scenes(embodiment: str, size: int) -> list[dict[str, Any]]:
    """Every scene this body can be placed in: name, finished, blocks in, its render."""
    env = xmagical.make_env(embodiment).unwrapped
    env.reset(seed=0)
    out = []
    for scene, finished in all_scenes():
        if not place_scene(env, scene):
            continue
        blocks_in = round(env.eval_score() * len(env.debris))
        if finished != (blocks_in == len(env.debris)):  # the catalogue's own check
            raise AssertionError(f"scene {scene.name!r} has {blocks_in} blocks in")
        out.append(
            {
                "name": scene.name,
                "finished": finished,
                "blocks_in": blocks_in,
                "frame": env.render_view("allo", size),
            }
        )
    env.close()
    return out


def check_scenes(
    reward: RewardModel, embodiments: list[str], keep_frames: bool = False
) -> dict[str, Any]:
    """Per body: every scene's reward, the worst finished and best unfinished scene,
    and the finish margin (the first minus the second); also the best finished scene
    and the optimum margin (best finished minus best unfinished: positive when the
    highest-paid scene is a finished one, what a policy maximising the reward needs,
    where the finish margin asks that every finished scene beat every unfinished one).
    ``keep_frames``: each scene keeps its render under ``frame`` (for pictures; not
    JSON)."""
    size = reward.render_size if isinstance(reward.render_size, int) else reward.image_size
    out: dict[str, Any] = {}
    for emb in embodiments:
        scenes = render_scenes(emb, size)
        frames = [s["frame"] if keep_frames else s.pop("frame") for s in scenes]
        values = reward(np.stack(frames))
        for scene, value in zip(scenes, values, strict=True):
            scene["reward"] = float(value)
        done = [s for s in scenes if s["finished"]]
        undone = [s for s in scenes if not s["finished"]]
        worst = min(done, key=lambda s: s["reward"])
        top = max(done, key=lambda s: s["reward"])
        best = max(undone, key=lambda s: s["reward"])
        out[emb] = {
            "finish_margin": worst["reward"] - best["reward"],
            "optimum_margin": top["reward"] - best["reward"],
            "worst_finished": {"name": worst["name"], "reward": worst["reward"]},
            "best_finished": {"name": top["name"], "reward": top["reward"]},
            "best_unfinished": {"name": best["name"], "reward": best["reward"]},
            "scenes": scenes,
        }
    return out
