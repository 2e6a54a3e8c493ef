"""The six task variants and the random draws each makes at reset.

One variant randomises one factor of the Demo scene (TestAll: every factor). Draws
happen in the original's order (dynamics, goal colour, layout y, layout x, shapes,
debris colours) from the env's own generator, so ``reset(seed=...)`` fixes the scene
(the original drew layouts from numpy's global generator: a defect we do not copy).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from xmagical.physics import Dynamics

DEMO_XS = (-0.5, 0.0, 0.5)
DEMO_Y = 0.0
LAYOUT_XS = (-0.8, -0.32, 0.16, 0.64)
LAYOUT_Y_RANGE = (-0.1, 0.5)
SHAPES = ("square", "pentagon", "star", "circle")
COLOURS = ("red", "green", "blue", "yellow")
# (low, high) of each Dynamics field under TestDynamics.
DYNAMICS_RANGES = {
    "robot_pos_force": (3.2, 5.5),
    "robot_rot_force": (0.7, 1.5),
    "finger_force": (2.5, 4.5),
    "debris_pos_force": (1.0, 1.8),
    "debris_rot_force": (0.07, 0.15),
}


@dataclass(frozen=True)
class Variant:
    name: str
    layout: bool = False
    shape: bool = False
    colour: bool = False
    dynamics: bool = False


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("Demo"),
        Variant("TestLayout", layout=True),
        Variant("TestShape", shape=True),
        Variant("TestColor", colour=True),
        Variant("TestDynamics", dynamics=True),
        Variant("TestAll", layout=True, shape=True, colour=True, dynamics=True),
    )
}


@dataclass(frozen=True)
class Scene:
    """Everything a reset decides: where the debris go, what they look like, the forces."""

    debris_xy: tuple[tuple[float, float], ...]
    debris_shapes: tuple[str, ...] = ("square",) * 3
    debris_colours: tuple[str, ...] = ("red",) * 3
    goal_colour: str = "red"
    dynamics: Dynamics = field(default_factory=Dynamics)


def sample_scene(variant: Variant, rng: np.random.Generator) -> Scene:
    dynamics = Dynamics()
    if variant.dynamics:
        dynamics = Dynamics(
            **{k: float(rng.uniform(lo, hi)) for k, (lo, hi) in DYNAMICS_RANGES.items()}
        )
    goal_colour = str(COLOURS[rng.integers(len(COLOURS))]) if variant.colour else "red"
    if variant.layout:
        y = float(rng.uniform(*LAYOUT_Y_RANGE))
        xs = [float(x) for x in rng.choice(LAYOUT_XS, size=3, replace=False)]
        debris_xy = tuple((x, y) for x in xs)
    else:
        debris_xy = tuple((x, DEMO_Y) for x in DEMO_XS)
    shapes = ("square",) * 3
    if variant.shape:
        shapes = tuple(str(SHAPES[i]) for i in rng.integers(len(SHAPES), size=3))
    colours = ("red",) * 3
    if variant.colour:
        colours = tuple(str(COLOURS[i]) for i in rng.integers(len(COLOURS), size=3))
    return Scene(debris_xy, shapes, colours, goal_colour, dynamics)
